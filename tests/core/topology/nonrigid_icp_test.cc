// core/topology/nonrigid_icp.h: a flat grid deformed onto a finer grid with
// a smooth bump lands on the bump without sliding far; bad schedules and
// weights are refused; a source that matches nothing stays where it is;
// only correspondences beyond the target's boundary are rejected.
#include "core/topology/nonrigid_icp.h"

#include <cmath>

#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"

namespace facetune {
namespace {

// A 41 x 41 grid of spacing 0.5 over [0, 20]^2 with a bump of height 2 at
// (10, 10).
Mesh BumpTarget() {
  Mesh m = testing::Grid(41);
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    const float x = 0.5f * m.positions(v, 0), y = 0.5f * m.positions(v, 1);
    const float r2 = (x - 10) * (x - 10) + (y - 10) * (y - 10);
    m.positions.row(v) << x, y, 2.0f * std::exp(-r2 / 20.0f);
  }
  return m;
}

bool Interior(const Mesh& grid, int64_t v) {
  const float x = grid.positions(v, 0), y = grid.positions(v, 1);
  return x > 3 && x < 17 && y > 3 && y < 17;
}

TEST(NonRigidIcpTest, AFlatGridLandsOnTheBump) {
  const Mesh source = testing::Grid(21);  // spacing 1 over [0, 20]^2
  const Mesh target = BumpTarget();
  const NicpTarget t(target);
  auto fitted = NonRigidIcp(source, t, NicpOptions());
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  ASSERT_EQ(fitted->rows(), source.num_vertices());
  double worst = 0, slide = 0;
  int interior = 0;
  for (int64_t v = 0; v < source.num_vertices(); ++v) {
    if (!Interior(source, v)) continue;
    ++interior;
    const Eigen::Vector3d p = fitted->row(v).transpose().cast<double>();
    worst = std::max(worst, std::sqrt(t.tree.Closest(p).squared_distance));
    slide +=
        (fitted->row(v).head<2>() - source.positions.row(v).head<2>()).norm();
  }
  EXPECT_LT(worst, 0.02);  // on the surface
  // And not slid along it: 0.100 mm on average, the grid's rim held to the
  // target's rim (max_boundary_match_distance) while its inside stretches
  // over the bump.
  EXPECT_LT(slide / interior, 0.12);
  const int64_t apex = 10 * 21 + 10;  // (10, 10)
  EXPECT_NEAR((*fitted)(apex, 2), 2.0, 0.02);
}

TEST(NonRigidIcpTest, BadSchedulesAndWeightsAreRefused) {
  const Mesh source = testing::Grid(5);
  const NicpTarget t(source);
  NicpOptions increasing;
  increasing.stiffness = {1, 2};
  EXPECT_EQ(NonRigidIcp(source, t, increasing).status().code(),
            absl::StatusCode::kInvalidArgument);
  NicpOptions empty;
  empty.stiffness = {};
  EXPECT_EQ(NonRigidIcp(source, t, empty).status().code(),
            absl::StatusCode::kInvalidArgument);
  NicpOptions no_rounds;
  no_rounds.iterations = 0;
  EXPECT_EQ(NonRigidIcp(source, t, no_rounds).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(NonRigidIcp(source, t, NicpOptions(), Eigen::VectorXd::Ones(3))
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(NonRigidIcpTest, APartThatMatchesNothingStaysWhereItIs) {
  const Mesh source = testing::Grid(5);
  const NicpTarget t(BumpTarget());
  auto fitted = NonRigidIcp(source, t, NicpOptions(),
                            Eigen::VectorXd::Zero(source.num_vertices()));
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  EXPECT_EQ(*fitted, source.positions);
}

// A point above a triangle that touches the boundary is kept; one beyond
// the boundary (its closest point on a boundary edge or corner) is not,
// however large the target's triangles are.
TEST(NonRigidIcpTest, OnlyPointsBeyondTheBoundaryAreRejected) {
  Mesh target = testing::Grid(3);  // 2 x 2 squares of side 1, all boundary
  target.positions *= 10.0f;       // triangles of side 10
  const NicpTarget t(target);
  Positions q(4, 3);
  q << 2, 3, 1,   // above a boundary triangle's interior
      5, -2, 1,   // beyond the edge y = 0
      -1, -1, 1,  // beyond the corner (0, 0)
      10, 10, 1;  // above the centre vertex
  Positions normals(4, 3);
  normals.rowwise() = Eigen::RowVector3f(0, 0, 1);
  NicpOptions o;
  o.max_distance = 100;
  const Matches m = MatchToTarget(q, normals, t, o);
  EXPECT_EQ(m.weight[0], 1);
  EXPECT_EQ(m.weight[1], 0);
  EXPECT_EQ(m.weight[2], 0);
  EXPECT_EQ(m.weight[3], 1);
}

// A vertex on the source's rim matches the target's rim within
// max_boundary_match_distance, even from above the surface, when the two
// surfaces lie on the same side of their rims; farther, facing the other
// way, or off the source's rim, the usual rules apply.
TEST(NonRigidIcpTest, RimVerticesMatchTheTargetsRim) {
  Mesh target = testing::Grid(3);
  target.positions *= 10.0f;
  const NicpTarget t(target);
  Positions q(4, 3);
  q << 5, 1, 0.5,  // 1 mm inside the edge y = 0, 0.5 above
      5, 1, 0.5,   // the same, not on the source's rim
      5, 8, 0.5,   // 8 mm from the rim
      5, 1, 0.5;   // on a rim whose surface lies towards -y
  Positions normals(4, 3);
  normals.rowwise() = Eigen::RowVector3f(0, 0, 1);
  Positions inward(4, 3);
  inward << 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0;
  NicpOptions o;
  o.max_boundary_match_distance = 2;
  const Matches m = MatchToTarget(q, normals, t, o, inward);
  EXPECT_TRUE(m.rim[0]);
  EXPECT_EQ(m.weight[0], 1);
  EXPECT_LT((m.points[0].point - Eigen::Vector3d(5, 0, 0)).norm(), 1e-9);
  EXPECT_FALSE(m.rim[1]);  // the surface below it
  EXPECT_LT((m.points[1].point - Eigen::Vector3d(5, 1, 0)).norm(), 1e-9);
  EXPECT_FALSE(m.rim[2]);
  EXPECT_EQ(m.weight[2], 1);
  EXPECT_FALSE(m.rim[3]);
  o.max_boundary_match_distance = 0;  // off
  EXPECT_FALSE(MatchToTarget(q, normals, t, o, inward).rim[0]);
  // The grid's rims point into it.
  const Positions in = RimInward(target);
  EXPECT_LT((in.row(1) - Eigen::RowVector3f(0, 1, 0)).norm(), 1e-6);
  EXPECT_EQ(in.row(4), Eigen::RowVector3f::Zero());  // the centre vertex
}

}  // namespace
}  // namespace facetune
