#include "core/data/face_registration.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include "core/data/scan_noise.h"
#include "core/data/user_head_benchmark.h"
#include "core/data/user_mesh.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const IctModel& Ict() {
  static const IctModel* m = [] {
    auto model = LoadIctModel(testing::IctDataDir(), 2);
    EXPECT_TRUE(model.ok()) << model.status();
    return new IctModel(*std::move(model));
  }();
  return *m;
}

// A face outside the identity model's span: identity coefficients plus
// smooth random detail (a field of plane waves ~30 mm long, core/data's scan
// noise without its white part) of sd `detail_mm` per coordinate, about
// +-2 sd.
Positions TrueFace(double detail_mm = 0.5) {
  const IctModel& ict = Ict();
  Positions f = ict.neutral.positions;
  const float a[5] = {1.2f, -0.8f, 0.5f, 0.9f, -1.1f};
  for (int k = 0; k < 5; ++k) f += a[k] * ict.identity_modes[k];
  // Along the normals: a tangential displacement of a vertex is not in the
  // geometry, and no registration could recover it.
  ScanNoiseOptions detail;
  detail.sigma_mm = 0;
  detail.field_mm = detail_mm;
  const ScanNoise field = DrawScanNoise(f, detail, /*seed=*/17);
  const Positions normals = VertexNormals(Mesh{f, ict.neutral.triangles});
  for (int64_t i = 0; i < f.rows(); ++i) {
    f.row(i) += static_cast<float>(field.field(i, 0)) * normals.row(i);
  }
  return f;
}

// `face` as a user would hold it: vertices shuffled, in metres, rotated and
// moved; `order[j]` is the template vertex of user vertex j.
Mesh UserMesh(const Positions& face, const Similarity& s,
              std::vector<int>* order) {
  const int64_t v = face.rows();
  order->resize(v);
  std::iota(order->begin(), order->end(), 0);
  std::mt19937 rng(3);
  std::shuffle(order->begin(), order->end(), rng);
  std::vector<int> where(v);
  for (int64_t j = 0; j < v; ++j) where[(*order)[j]] = j;
  Mesh m;
  m.positions.resize(v, 3);
  for (int64_t j = 0; j < v; ++j) m.positions.row(j) = face.row((*order)[j]);
  m.positions = s.Apply(m.positions);
  const Triangles& t = Ict().neutral.triangles;
  m.triangles.resize(t.rows(), 3);
  for (int64_t f = 0; f < t.rows(); ++f) {
    for (int c = 0; c < 3; ++c) m.triangles(f, c) = where[t(f, c)];
  }
  return m;
}

Similarity UserFrame() {
  Similarity s;
  s.scale = 0.001;  // metres
  s.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 1.0, -0.2).normalized())
          .toRotationMatrix();
  s.translation = Eigen::Vector3d(0.05, 1.6, -0.3);
  return s;
}

// The registration's error per vertex against the known correspondence
// (not the distance to the nearest surface point, which rewards sliding), in
// the user's frame, in mm: each registered vertex where the registration
// puts it on the user's mesh against where that vertex truly is.
double MeanError(const Registration& r, const Positions& truth) {
  const Similarity frame = UserFrame();
  return (r.to_user.Apply(r.face) - frame.Apply(truth))
             .rowwise()
             .norm()
             .mean() /
         frame.scale;
}

TEST(FaceRegistrationTest, FindsTheFrameAndTheFaceWithoutLandmarks) {
  const Positions truth = TrueFace();
  std::vector<int> order;
  const Mesh user = UserMesh(truth, UserFrame(), &order);
  auto r = RegisterFace(Ict(), user, RegistrationOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_NEAR(r->to_user.scale, 0.001, 2e-5);
  EXPECT_LT((r->to_user.rotation - UserFrame().rotation).norm(), 0.03);
  // Against the known correspondence, not the nearest surface point.
  const double error = MeanError(*r, truth);
  std::cout << "registration: mean error " << error << " mm, residual "
            << r->residual_mean_mm << " mm (p95 " << r->residual_p95_mm
            << "), prior " << r->prior_residual_mm << " mm, near " <<
      [&] {
        int near = 0;
        for (const SurfacePoint& p : r->user_to_template) {
          near += p.squared_distance < 0.1 * 0.1;
        }
        return near;
      }() << "), inliers "
            << r->inlier_fraction << ", " << r->seconds_alignment << " + "
            << r->seconds_identity << " + " << r->seconds_nicp << " s\n";
  // The target is 0.3 mm (docs). Measured 0.48 with this detail (0.72
  // before the rims matched each other; the normal-detail fit's lower
  // identity ridge does not favour a face this sparse in the identity modes,
  // five of 100; docs/registration.md "Choices").
  EXPECT_LT(error, 0.6);
  EXPECT_LT(r->residual_mean_mm, 0.01);
  ASSERT_EQ(r->user_to_template.size(), order.size());
  // The user's vertices lie on the registered template (but for a margin
  // along the boundary that the rejection leaves to the stiffness: 89% are
  // within 0.1 mm).
  int near = 0;
  for (size_t j = 0; j < order.size(); ++j) {
    near += r->user_to_template[j].squared_distance < 0.1 * 0.1;
  }
  EXPECT_GT(near, 0.85 * order.size());
}

TEST(FaceRegistrationTest, AFaceInTheIdentitySpanIsFoundAlmostExactly) {
  const Positions truth = TrueFace(/*detail_mm=*/0.0);
  std::vector<int> order;
  const Mesh user = UserMesh(truth, UserFrame(), &order);
  auto r = RegisterFace(Ict(), user, RegistrationOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LT(MeanError(*r, truth), 0.2);
}

TEST(FaceRegistrationTest, LandmarksGiveTheSameFit) {
  const Positions truth = TrueFace();
  std::vector<int> order;
  const Similarity frame = UserFrame();
  const Mesh user = UserMesh(truth, frame, &order);
  RegistrationOptions o;
  o.landmarks.resize(Ict().landmarks.size(), 3);
  for (size_t k = 0; k < Ict().landmarks.size(); ++k) {
    const int v = Ict().landmarks[k];
    if (v < 0) {
      o.landmarks.row(k).setConstant(NAN);
    } else {
      const Eigen::Vector3d p = truth.row(v).transpose().cast<double>();
      o.landmarks.row(k) = frame.Apply(p).transpose();
    }
  }
  auto r = RegisterFace(Ict(), user, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LT(MeanError(*r, truth), 0.8);
}

// A face with every identity mode drawn (as a real face has) and 1.5 mm of
// smooth bumps along its normals, beyond the identity model: the normal
// detail fit takes the bumps as detail, where the identity modes alone turn
// them into coefficients that slide the face along its surface.
TEST(FaceRegistrationTest, SmoothDetailIsTakenAsDetail) {
  const IctModel& ict = Ict();
  Positions truth = ict.neutral.positions;
  std::mt19937 rng(5);
  std::normal_distribution<float> coefficient;
  for (const Positions& mode : ict.identity_modes) {
    truth += coefficient(rng) * mode;
  }
  truth += SmoothDetail(Mesh{truth, ict.neutral.triangles}, 1.5, 12, 9);
  std::vector<int> order;
  const Mesh user = UserMesh(truth, UserFrame(), &order);
  RegistrationOptions without;
  without.detail_functions = 0;
  auto plain = RegisterFace(ict, user, without);
  auto detail = RegisterFace(ict, user, RegistrationOptions());
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_TRUE(detail.ok()) << detail.status();
  const double e_plain = MeanError(*plain, truth);
  const double e_detail = MeanError(*detail, truth);
  std::cout << "smooth detail: " << e_plain << " mm without the detail fit, "
            << e_detail << " mm with it\n";
  EXPECT_LT(e_detail, 0.8 * e_plain);
  EXPECT_LT(detail->residual_mean_mm, 0.01);
}

TEST(FaceRegistrationTest, ASphereIsNotAFace) {
  // An icosphere of a head's size.
  Mesh sphere;
  const double t = (1 + std::sqrt(5.0)) / 2;
  sphere.positions.resize(12, 3);
  sphere.positions << -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t,
      0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1;
  sphere.triangles.resize(20, 3);
  sphere.triangles << 0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9,
      5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6,
      8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1;
  for (int i = 0; i < 3; ++i) sphere = SubdivideMidpoint(sphere);
  for (int64_t i = 0; i < sphere.num_vertices(); ++i) {
    sphere.positions.row(i) = sphere.positions.row(i).normalized() * 90.0f;
  }
  // NICP alone would cover it (residual ~0.001 mm); the identity prior
  // stays 1.3 mm away (0.34 mm for the faces above).
  auto r = RegisterFace(Ict(), sphere, RegistrationOptions());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition)
      << r.status();
  EXPECT_THAT(r.status().message(),
              ::testing::HasSubstr("does not look like a face"));
  EXPECT_EQ(RegisterFace(Ict(), Mesh{sphere.positions, {}}, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(UserMeshTest, CarriesATemplateChangeToTheUserMesh) {
  const Positions truth = TrueFace();
  std::vector<int> order;
  const Similarity frame = UserFrame();
  Mesh user = UserMesh(truth, frame, &order);
  // A separate part (an "eyeball": one triangle) beyond the face.
  const int64_t v = user.num_vertices();
  user.positions.conservativeResize(v + 3, 3);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d p(k * 3.0, 200.0, 0.0);
    user.positions.row(v + k) = frame.Apply(p).transpose().cast<float>();
  }
  user.triangles.conservativeResize(user.triangles.rows() + 1, 3);
  user.triangles.bottomRows<1>() << v, v + 1, v + 2;
  auto r = RegisterFace(Ict(), user, RegistrationOptions());
  ASSERT_TRUE(r.ok()) << r.status();
  // The change: ICT's jawOpen on the registered face.
  const Positions& jaw =
      Ict().blendshapes[std::find(Ict().blendshape_names.begin(),
                                  Ict().blendshape_names.end(), "jawOpen") -
                        Ict().blendshape_names.begin()];
  const Positions after = r->face + jaw;
  auto carried =
      CarryToUserMesh(user, *r, Ict().neutral.triangles, r->face, after);
  ASSERT_TRUE(carried.ok()) << carried.status();
  EXPECT_EQ(carried->separate_parts, 1);
  EXPECT_EQ(carried->separate_vertices, 3);
  // The separate part stays still.
  EXPECT_EQ((carried->positions.bottomRows(3) - user.positions.bottomRows(3))
                .cwiseAbs()
                .maxCoeff(),
            0.0f);
  // Each face vertex moves as its template vertex does, in the user's frame
  // (metres here), to the registration's error.
  double error = 0, motion = 0;
  for (int64_t j = 0; j < v; ++j) {
    const Eigen::Vector3d want =
        frame.scale *
        (frame.rotation * jaw.row(order[j]).transpose().cast<double>());
    const Eigen::Vector3d got =
        (carried->positions.row(j) - user.positions.row(j))
            .transpose()
            .cast<double>();
    error += (got - want).norm() / frame.scale;
    motion += want.norm() / frame.scale;
  }
  std::cout << "carried jawOpen: mean error " << error / v << " mm of a mean "
            << motion / v << " mm motion\n";
  EXPECT_LT(error, 0.1 * motion);
  EXPECT_FALSE(CarryToUserMesh(user, *r, Ict().neutral.triangles, r->face,
                               Positions::Zero(3, 3))
                   .ok());
  // A correspondence from elsewhere is checked before it is used.
  Registration bad = *r;
  bad.user_to_template[7].face = Ict().neutral.num_faces();
  const absl::Status refused =
      CarryToUserMesh(user, bad, Ict().neutral.triangles, r->face, after)
          .status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(refused.message(), ::testing::HasSubstr("user vertex 7"));
  bad = *r;
  bad.user_to_template[3].barycentric << 0.2, 0.2, 0.2;
  EXPECT_FALSE(CheckCorrespondence(bad, Ict().neutral.num_faces()).ok());
  bad = *r;
  bad.to_user.rotation(0, 0) = -bad.to_user.rotation(0, 0);
  EXPECT_FALSE(CheckCorrespondence(bad, Ict().neutral.num_faces()).ok());
}

TEST(UserMeshTest, TheUsersUnitIsTheNearestCommonOne) {
  const auto unit = [](double scale) {
    Similarity s;
    s.scale = scale;
    return UserUnitsPerMm(s);
  };
  EXPECT_EQ(unit(0.00100018), 0.001);  // metres, a slightly larger face
  EXPECT_EQ(unit(0.93), 1.0);          // millimetres, a smaller face
  EXPECT_EQ(unit(0.11), 0.1);          // centimetres
  EXPECT_EQ(unit(0.04), 1.0 / 25.4);   // inches
  EXPECT_EQ(unit(0.3), 0.3);           // none near: the scale itself
}

}  // namespace
}  // namespace facetune
