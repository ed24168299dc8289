#include "core/eval/deformation_transfer.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "core/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using Matrix3Xd = Eigen::Matrix<double, Eigen::Dynamic, 3>;

const Mesh& Identity000() {
  static const Mesh* mesh = [] {
    auto m = ReadMesh(testing::IctDataDir() + "/identity/identity000.obj");
    if (!m.ok()) {
      std::cerr << m.status() << "\n";
      std::abort();
    }
    return new Mesh(*std::move(m));
  }();
  return *mesh;
}

// p -> linear * p + offset, row by row, in double.
Positions Affine(const Positions& p, const Eigen::Matrix3d& linear,
                 const Eigen::Vector3d& offset) {
  const Matrix3Xd out =
      (p.cast<double>() * linear.transpose()).rowwise() + offset.transpose();
  return out.cast<float>();
}

// The documented convention: an affine motion of the whole source lands on
// the target as the same affine map.
Positions Expected(const Positions& target, const Eigen::Matrix3d& linear,
                   const Eigen::Vector3d& offset) {
  return Affine(target, linear, offset);
}

TEST(DeformationTransferTest, RigidMotionTransfersExactly) {
  const Mesh& source = testing::IctNeutral();
  const Mesh& target = Identity000();
  auto dt = DeformationTransfer::Create(target);
  ASSERT_TRUE(dt.ok()) << dt.status();
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  const Positions moved =
      Affine(source.positions, rotation, Eigen::Vector3d(5, -3, 12));
  auto result = dt->Transfer(source.positions, moved);
  ASSERT_TRUE(result.ok()) << result.status();
  const Positions expected =
      Expected(target.positions, rotation, Eigen::Vector3d(5, -3, 12));
  EXPECT_LT(MaxVertexDistance(*result, expected), 1e-3);
}

TEST(DeformationTransferTest, UniformScaleTransfersExactly) {
  const Mesh& source = testing::IctNeutral();
  const Mesh& target = Identity000();
  auto dt = DeformationTransfer::Create(target);
  ASSERT_TRUE(dt.ok()) << dt.status();
  const Eigen::Matrix3d scale = 1.3 * Eigen::Matrix3d::Identity();
  const Positions scaled =
      Affine(source.positions, scale, Eigen::Vector3d(0, 1, 0));
  auto result = dt->Transfer(source.positions, scaled);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(MaxVertexDistance(*result, Expected(target.positions, scale,
                                                Eigen::Vector3d(0, 1, 0))),
            1e-3);
}

TEST(DeformationTransferTest, IdentityDeformationReturnsTarget) {
  const Mesh& target = Identity000();
  auto dt = DeformationTransfer::Create(target);
  ASSERT_TRUE(dt.ok()) << dt.status();
  EXPECT_EQ(dt->num_vertices(), target.num_vertices());
  EXPECT_EQ(dt->num_skipped_triangles(), 0);
  const Positions& s = testing::IctNeutral().positions;
  auto result = dt->Transfer(s, s);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(MaxVertexDistance(*result, target.positions), 1e-3);
}

TEST(DeformationTransferTest, JawOpenOnAnotherIdentity) {
  auto jaw = ReadMesh(testing::IctDataDir() + "/expression/jawOpen.obj");
  ASSERT_TRUE(jaw.ok()) << jaw.status();
  const Positions& s0 = testing::IctNeutral().positions;
  const Positions& s1 = jaw->positions;
  const Mesh& target = Identity000();

  const auto t0 = std::chrono::steady_clock::now();
  auto dt = DeformationTransfer::Create(target);
  const auto t1 = std::chrono::steady_clock::now();
  ASSERT_TRUE(dt.ok()) << dt.status();
  auto result = dt->Transfer(s0, s1);
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_TRUE(result.ok()) << result.status();
  std::cout << "ICT Create "
            << std::chrono::duration<double, std::milli>(t1 - t0).count()
            << " ms, Transfer "
            << std::chrono::duration<double, std::milli>(t2 - t1).count()
            << " ms (" << dt->num_unknowns() << " unknowns, "
            << dt->num_components() << " components)\n";
  ASSERT_TRUE(result->allFinite());

  const Positions offset_copy = target.positions + (s1 - s0);
  const double diff = MaxVertexDistance(*result, offset_copy);
  const double rms_source = std::sqrt((s1 - s0).rowwise().squaredNorm().mean());
  const double rms_result =
      std::sqrt((*result - target.positions).rowwise().squaredNorm().mean());
  const double max_source = MaxVertexDistance(s1, s0);
  std::cout << "jawOpen: max |source offset| " << max_source
            << " mm, rms source " << rms_source << " mm, rms result "
            << rms_result << " mm, max |result - offset copy| " << diff
            << " mm\n";
  // Different from offset copy (the target's shape matters) ...
  EXPECT_GT(diff, 0.1);
  // ... but a displacement of similar size.
  EXPECT_GT(rms_result, 0.7 * rms_source);
  EXPECT_LT(rms_result, 1.4 * rms_source);
  EXPECT_LT(diff, 0.5 * max_source);
}

TEST(DeformationTransferTest, ShapeMismatchAndBadInputAreErrors) {
  const Mesh& target = testing::IctNeutral();
  auto dt = DeformationTransfer::Create(target);
  ASSERT_TRUE(dt.ok());
  const Positions& s = target.positions;
  const Positions shorter = s.topRows(s.rows() - 1);
  EXPECT_EQ(dt->Transfer(shorter, shorter).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(dt->Transfer(s, shorter).status().code(),
            absl::StatusCode::kInvalidArgument);
  Positions nan = s;
  nan(3, 1) = std::nanf("");
  EXPECT_EQ(dt->Transfer(s, nan).status().code(),
            absl::StatusCode::kInvalidArgument);

  EXPECT_EQ(DeformationTransfer::Create(Mesh{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  Mesh bad = target;
  bad.triangles(5, 1) = static_cast<int32_t>(bad.num_vertices());
  EXPECT_EQ(DeformationTransfer::Create(bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  Mesh flat;
  flat.positions = Positions::Zero(3, 3);
  flat.triangles.resize(1, 3);
  flat.triangles << 0, 1, 2;
  EXPECT_EQ(DeformationTransfer::Create(flat).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Two separate triangles plus an unreferenced vertex and a zero-area
// triangle: components translate independently, nothing is NaN.
TEST(DeformationTransferTest, DegenerateTrianglesAndComponents) {
  Mesh target;
  target.positions.resize(8, 3);
  target.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0,  // component 0
      5, 0, 0, 6, 0, 0, 5, 1, 0,                  // component 1
      9, 9, 9,                                    // unreferenced
      2, 2, 2;                                    // only in a degenerate face
  target.triangles.resize(3, 3);
  target.triangles << 0, 1, 2, 3, 4, 5, 7, 7, 1;
  auto dt = DeformationTransfer::Create(target);
  ASSERT_TRUE(dt.ok()) << dt.status();
  EXPECT_EQ(dt->num_skipped_triangles(), 1);
  EXPECT_EQ(dt->num_components(), 2);

  // Source: same shape; it moves component 1 by (0, 0, 3), vertex 6 by
  // (1, 0, 0), and collapses nothing. Its reference has a zero-area
  // triangle where the target's first one is (Q = identity there).
  Positions s0 = target.positions;
  s0.row(2) = s0.row(1);
  Positions s1 = s0;
  for (int v = 3; v < 6; ++v) s1(v, 2) += 3;
  s1(6, 0) += 1;
  auto result = dt->Transfer(s0, s1);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->allFinite());
  Positions expected = target.positions;
  for (int v = 3; v < 6; ++v) expected(v, 2) += 3;
  expected(6, 0) += 1;
  EXPECT_LT(MaxVertexDistance(*result, expected), 1e-5);

  // A source deformed triangle collapsing to a point is finite too.
  Positions collapsed = s0;
  collapsed.row(4) = collapsed.row(3);
  collapsed.row(5) = collapsed.row(3);
  auto squashed = dt->Transfer(s0, collapsed);
  ASSERT_TRUE(squashed.ok()) << squashed.status();
  EXPECT_TRUE(squashed->allFinite());
  EXPECT_LT((squashed->row(4) - squashed->row(3)).norm(), 1e-4);
}

TEST(DeformationTransferTest, AreaWeightedAlsoExactForRigidMotion) {
  const Mesh& target = Identity000();
  DeformationTransferOptions options;
  options.area_weighted = true;
  auto dt = DeformationTransfer::Create(target, options);
  ASSERT_TRUE(dt.ok()) << dt.status();
  const Positions& s0 = testing::IctNeutral().positions;
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(-0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Positions s1 = Affine(s0, rotation, Eigen::Vector3d(1, 2, 3));
  auto result = dt->Transfer(s0, s1);
  ASSERT_TRUE(result.ok());
  EXPECT_LT(MaxVertexDistance(*result, Expected(target.positions, rotation,
                                                Eigen::Vector3d(1, 2, 3))),
            1e-3);
  // Moving the object keeps it usable.
  DeformationTransfer moved = std::move(*dt);
  EXPECT_TRUE(moved.Transfer(s0, s1).ok());
}

TEST(DeformationTransferTest, ConcurrentTransfersAgree) {
  auto dt = DeformationTransfer::Create(Identity000());
  ASSERT_TRUE(dt.ok());
  const Positions& s0 = testing::IctNeutral().positions;
  auto jaw = ReadMesh(testing::IctDataDir() + "/expression/jawOpen.obj");
  ASSERT_TRUE(jaw.ok());
  auto serial = dt->Transfer(s0, jaw->positions);
  ASSERT_TRUE(serial.ok());
  std::vector<Positions> results(4);
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&, i] {
      auto r = dt->Transfer(s0, jaw->positions);
      if (r.ok()) results[i] = *std::move(r);
    });
  }
  for (std::thread& t : threads) t.join();
  for (const Positions& r : results) EXPECT_EQ(r, *serial);
}

}  // namespace
}  // namespace facetune
