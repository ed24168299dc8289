#include "core/topology/hierarchy.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/topology/closest_point.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

// Each undirected edge is used by at most two faces, and by two faces only
// in opposite directions (consistent orientation); no face repeats a corner.
void ExpectManifold(const Mesh& m, const std::string& what) {
  std::map<std::pair<int, int>, int> directed;
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = m.triangles(f, k), b = m.triangles(f, (k + 1) % 3);
      ASSERT_NE(a, b) << what << " face " << f;
      const int uses = ++directed[std::make_pair(a, b)];
      ASSERT_EQ(uses, 1) << what << ": directed edge " << a << "->" << b
                         << " used twice";
    }
  }
  for (const auto& [e, n] : directed) {
    (void)n;
    // Both directions at most once each, so <= 2 faces per edge.
    ASSERT_LE(directed.count({e.second, e.first}), 1u);
  }
}

struct Distances {
  double mean = 0;
  double max = 0;
};

// Distance between each fine vertex and its up-sampled position.
Distances UpsampleDistance(const Mesh& fine, const HierarchyLevel& level) {
  const Positions up = ApplySparseOp(level.up, level.mesh.positions);
  Distances d;
  for (int64_t i = 0; i < fine.num_vertices(); ++i) {
    const double e = (up.row(i) - fine.positions.row(i)).cast<double>().norm();
    d.mean += e;
    d.max = std::max(d.max, e);
  }
  d.mean /= static_cast<double>(fine.num_vertices());
  return d;
}

void CheckLevel(const Mesh& fine, const HierarchyLevel& level,
                const std::string& what) {
  const int64_t nc = level.mesh.num_vertices();
  const int64_t nf = fine.num_vertices();
  ASSERT_OK(ValidateSparseOp(level.down));
  ASSERT_OK(ValidateSparseOp(level.up));
  ASSERT_EQ(level.down.out, nc);
  ASSERT_EQ(level.down.in, nf);
  ASSERT_EQ(level.up.out, nf);
  ASSERT_EQ(level.up.in, nc);
  ASSERT_EQ(static_cast<int64_t>(level.kept.size()), nc);
  ASSERT_TRUE(std::is_sorted(level.kept.begin(), level.kept.end()));
  // Survivors keep their positions; down selects them.
  for (int64_t j = 0; j < nc; ++j) {
    ASSERT_EQ(level.mesh.positions.row(j), fine.positions.row(level.kept[j]))
        << what;
  }
  const Positions down = ApplySparseOp(level.down, fine.positions);
  ASSERT_EQ(down, level.mesh.positions) << what;
  // down(up(x)) == x, exactly, for any coarse x.
  const Positions round =
      ApplySparseOp(level.down, ApplySparseOp(level.up, level.mesh.positions));
  ASSERT_EQ(round, level.mesh.positions) << what;
  // Up rows: non-negative weights summing to 1.
  std::vector<double> sum(nf, 0.0);
  for (int64_t k = 0; k < level.up.nnz(); ++k) {
    ASSERT_GE(level.up.values[k], 0.0f) << what;
    sum[level.up.rows[k]] += level.up.values[k];
  }
  for (int64_t i = 0; i < nf; ++i) {
    ASSERT_NEAR(sum[i], 1.0, 1e-5) << what << " row " << i;
  }
  ExpectManifold(level.mesh, what);
}

TEST(ClosestPointTest, EricsonRegions) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  auto bary = [&](double x, double y, double z) {
    return ClosestPointBarycentric({x, y, z}, a, b, c);
  };
  EXPECT_EQ(bary(-1, -1, 3), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(bary(2, -0.5, 0), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(bary(-0.1, 5, 1), Eigen::Vector3d(0, 0, 1));
  EXPECT_TRUE(bary(0.25, -2, 1).isApprox(Eigen::Vector3d(0.75, 0.25, 0)));
  EXPECT_TRUE(bary(-3, 0.5, 0).isApprox(Eigen::Vector3d(0.5, 0, 0.5)));
  EXPECT_TRUE(bary(1, 1, 0).isApprox(Eigen::Vector3d(0, 0.5, 0.5)));
  EXPECT_TRUE(bary(0.2, 0.3, 7).isApprox(Eigen::Vector3d(0.5, 0.2, 0.3)));
  // Degenerate: collinear corners behave as their segment.
  const Eigen::Vector3d w =
      ClosestPointBarycentric({0.5, 1, 0}, a, b, Eigen::Vector3d(2, 0, 0));
  EXPECT_NEAR((w[0] * a + w[1] * b + w[2] * Eigen::Vector3d(2, 0, 0))
                  .isApprox(Eigen::Vector3d(0.5, 0, 0)),
              1, 0);
}

TEST(ClosestPointTest, TreeMatchesBruteForce) {
  const Mesh& ict = testing::IctNeutral();
  const TriangleTree tree(ict);
  for (int i = 0; i < ict.num_vertices(); i += 97) {
    const Eigen::Vector3d q =
        ict.positions.row(i).transpose().cast<double>() +
        Eigen::Vector3d(3.0 * std::sin(i), 2.0 * std::cos(i), 1.5);
    double best = 1e300;
    for (int64_t f = 0; f < ict.num_faces(); ++f) {
      const Eigen::Vector3d p0 =
          ict.positions.row(ict.triangles(f, 0)).transpose().cast<double>();
      const Eigen::Vector3d p1 =
          ict.positions.row(ict.triangles(f, 1)).transpose().cast<double>();
      const Eigen::Vector3d p2 =
          ict.positions.row(ict.triangles(f, 2)).transpose().cast<double>();
      const Eigen::Vector3d w = ClosestPointBarycentric(q, p0, p1, p2);
      best = std::min(best,
                      (q - (w[0] * p0 + w[1] * p1 + w[2] * p2)).squaredNorm());
    }
    EXPECT_NEAR(tree.Closest(q).squared_distance, best, 1e-9) << i;
  }
}

TEST(HierarchyTest, GridLevels) {
  const Mesh grid = testing::Grid(9);
  HierarchyOptions o;
  o.levels = 2;
  ASSERT_OK_AND_ASSIGN(h, BuildHierarchy(grid, o));
  ASSERT_EQ(h.levels.size(), 2u);
  EXPECT_EQ(h.levels[0].mesh.num_vertices(), 21);  // ceil(81 / 4)
  EXPECT_EQ(h.levels[1].mesh.num_vertices(), 6);   // ceil(21 / 4)
  for (size_t l = 0; l < h.levels.size(); ++l) {
    CheckLevel(h.MeshAt(l), h.levels[l], "grid level " + std::to_string(l));
    // A flat grid stays flat: every up-sampled point lies in z = 0.
    const Positions up =
        ApplySparseOp(h.levels[l].up, h.levels[l].mesh.positions);
    EXPECT_EQ(up.col(2).cwiseAbs().maxCoeff(), 0.0f);
  }
}

TEST(HierarchyTest, RejectsNonManifoldAndBadOptions) {
  const auto h = BuildHierarchy(testing::NonManifoldFin());
  ASSERT_FALSE(h.ok());
  EXPECT_THAT(std::string(h.status().message()), HasSubstr("face 2"));
  HierarchyOptions o;
  o.factor = 0;
  EXPECT_FALSE(BuildHierarchy(testing::Grid(3), o).ok());
}

TEST(HierarchyTest, IctLevelsOperatorsAndDistance) {
  const Mesh& ict = testing::IctNeutral();
  const auto start = std::chrono::steady_clock::now();
  ASSERT_OK_AND_ASSIGN(h, BuildHierarchy(ict));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  ASSERT_EQ(h.levels.size(), 4u);
  const int64_t expected[] = {1677, 420, 105, 27};
  // Distance (mm) from each fine vertex to its up-sampled position, i.e. to
  // the coarse surface. Measured (Release): mean / max 0.070 / 3.17,
  // 0.291 / 1.96, 1.16 / 6.72, 4.37 / 22.5; the bounds leave about 30% for
  // changes in tie-breaking. The face is ~271 mm across.
  const double mean_bound[] = {0.1, 0.4, 1.5, 6.0};
  const double max_bound[] = {4.0, 2.6, 9.0, 30.0};
  for (size_t l = 0; l < 4; ++l) {
    EXPECT_EQ(h.levels[l].mesh.num_vertices(), expected[l]);
    CheckLevel(h.MeshAt(l), h.levels[l], "ICT level " + std::to_string(l + 1));
    const Distances d = UpsampleDistance(h.MeshAt(l), h.levels[l]);
    std::cout << "level " << l + 1 << ": " << h.levels[l].mesh.num_vertices()
              << " vertices, " << h.levels[l].mesh.num_faces()
              << " faces; up-sampling distance mean " << d.mean << " max "
              << d.max << "\n";
    EXPECT_LT(d.mean, mean_bound[l]) << "level " << l + 1;
    EXPECT_LT(d.max, max_bound[l]) << "level " << l + 1;
  }
  std::cout << "built in " << seconds << " s; bounding box diagonal "
            << BoundingBoxDiagonal(ict.positions) << "\n";
  ASSERT_OK_AND_ASSIGN(again, BuildHierarchy(ict));
  EXPECT_TRUE(HierarchiesEqual(h, again));
}

Eigen::Vector3d FaceNormal(const Mesh& m, int64_t f) {
  const Eigen::Vector3d a =
      m.positions.row(m.triangles(f, 0)).transpose().cast<double>();
  const Eigen::Vector3d b =
      m.positions.row(m.triangles(f, 1)).transpose().cast<double>();
  const Eigen::Vector3d c =
      m.positions.row(m.triangles(f, 2)).transpose().cast<double>();
  return (b - a).cross(c - a);
}

// No coarse face is flipped against the finer-level face it came from.
TEST(HierarchyTest, IctCoarseFacesAreNotFlipped) {
  ASSERT_OK_AND_ASSIGN(h, BuildHierarchy(testing::IctNeutral()));
  for (size_t l = 0; l < h.levels.size(); ++l) {
    const HierarchyLevel& level = h.levels[l];
    const Mesh& fine = h.MeshAt(l);
    ASSERT_EQ(static_cast<int64_t>(level.face_origin.size()),
              level.mesh.num_faces());
    int flipped = 0;
    double min_cos = 1;
    for (int64_t f = 0; f < level.mesh.num_faces(); ++f) {
      const int64_t g = level.face_origin[f];
      const Eigen::Vector3d n = FaceNormal(level.mesh, f).normalized();
      const Eigen::Vector3d n0 = FaceNormal(fine, g).normalized();
      min_cos = std::min(min_cos, n.dot(n0));
      if (n.dot(n0) <= 0) ++flipped;
    }
    std::cout << "level " << l + 1 << ": smallest cos to the origin face "
              << min_cos << "\n";
    EXPECT_EQ(flipped, 0) << "level " << l + 1;
  }
}

TEST(HierarchyTest, IctSubdividedLevels) {
  const Mesh& fine = testing::IctSubdivided();
  const auto start = std::chrono::steady_clock::now();
  ASSERT_OK_AND_ASSIGN(h, BuildHierarchy(fine));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  ASSERT_EQ(h.levels.size(), 4u);
  for (size_t l = 0; l < 4; ++l) {
    EXPECT_EQ(h.levels[l].mesh.num_vertices(),
              (h.MeshAt(l).num_vertices() + 3) / 4);
    CheckLevel(h.MeshAt(l), h.levels[l], "level " + std::to_string(l + 1));
    const Distances d = UpsampleDistance(h.MeshAt(l), h.levels[l]);
    std::cout << "level " << l + 1 << ": " << h.levels[l].mesh.num_vertices()
              << " vertices; up-sampling distance mean " << d.mean << " max "
              << d.max << "\n";
  }
  std::cout << fine.num_vertices() << " vertices, built in " << seconds
            << " s\n";
}

}  // namespace
}  // namespace facetune
