#include "core/topology/laplacian.h"

#include <cmath>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Unit square split along (0, 2): neighbours 0: 1 2 3, 1: 0 2, 2: 0 1 3,
// 3: 0 2. |mean of neighbours - vertex|: v0 |(2/3, 2/3)| = 2 sqrt(2) / 3,
// v1 |(-1/2, 1/2)| = sqrt(2) / 2, v2 as v0, v3 as v1; the mean over the
// four vertices is 7 sqrt(2) / 12.
Mesh Square() {
  Mesh m;
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.triangles.resize(2, 3);
  m.triangles << 0, 1, 2, 0, 2, 3;
  return m;
}

TEST(LaplacianTest, NeighbourLists) {
  ASSERT_OK_AND_ASSIGN(lap, UniformLaplacian::Create(Square()));
  EXPECT_EQ(lap.num_vertices(), 4);
  EXPECT_THAT(lap.offsets(), ElementsAre(0, 3, 5, 8, 10));
  EXPECT_THAT(lap.neighbors(), ElementsAre(1, 2, 3, 0, 2, 0, 1, 3, 0, 2));
}

TEST(LaplacianTest, HandComputedSquare) {
  const Mesh sq = Square();
  ASSERT_OK_AND_ASSIGN(lap, UniformLaplacian::Create(sq));
  ASSERT_OK_AND_ASSIGN(one, lap.Loss(std::vector<Positions>{sq.positions}));
  EXPECT_NEAR(one, 7 * std::sqrt(2.0) / 12, 1e-7);
  // A batch: the mean of the per-mesh losses (the second is scaled by 2).
  const Positions twice = 2 * sq.positions;
  ASSERT_OK_AND_ASSIGN(batch,
                       lap.Loss(std::vector<Positions>{sq.positions, twice}));
  EXPECT_NEAR(batch, 1.5 * 7 * std::sqrt(2.0) / 12, 1e-7);
  // Same through the flat [B, V, 3] form.
  std::vector<float> flat(sq.positions.data(), sq.positions.data() + 12);
  flat.insert(flat.end(), twice.data(), twice.data() + 12);
  ASSERT_OK_AND_ASSIGN(batch_flat, lap.LossFlat(flat));
  EXPECT_DOUBLE_EQ(batch_flat, batch);
}

// PyTorch3D's convention: an isolated vertex has L x = -x.
TEST(LaplacianTest, IsolatedVertexCountsItsNorm) {
  Mesh m = Square();
  m.positions.conservativeResize(5, 3);
  m.positions.row(4) << 1, 2, 2;
  ASSERT_OK_AND_ASSIGN(lap, UniformLaplacian::Create(m));
  ASSERT_OK_AND_ASSIGN(loss, lap.Loss(std::vector<Positions>{m.positions}));
  EXPECT_NEAR(loss, (7 * std::sqrt(2.0) / 3 + 3) / 5, 1e-7);
}

TEST(LaplacianTest, SparseOperatorMatchesLoss) {
  const Mesh& ict = testing::IctNeutral();
  ASSERT_OK_AND_ASSIGN(lap, UniformLaplacian::Create(ict));
  const SparseOp op = lap.AsSparseOp();
  ASSERT_OK(ValidateSparseOp(op));
  const Positions lx = ApplySparseOp(op, ict.positions);
  double mean = 0;
  for (int64_t i = 0; i < lx.rows(); ++i) {
    mean += lx.row(i).cast<double>().norm();
  }
  mean /= static_cast<double>(lx.rows());
  ASSERT_OK_AND_ASSIGN(loss, lap.Loss(std::vector<Positions>{ict.positions}));
  EXPECT_NEAR(loss, mean, 1e-4 * mean);
  EXPECT_GT(loss, 0);
}

TEST(LaplacianTest, RejectsBadInput) {
  ASSERT_OK_AND_ASSIGN(lap, UniformLaplacian::Create(Square()));
  const auto bad = lap.LossFlat(std::vector<float>(11, 0.0f));
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()),
              HasSubstr("multiple of V * 3"));
  EXPECT_FALSE(lap.Loss(std::vector<Positions>{}).ok());
  EXPECT_FALSE(lap.Loss(std::vector<Positions>{Positions::Zero(3, 3)}).ok());
  Mesh broken = Square();
  broken.triangles(1, 2) = 7;
  EXPECT_FALSE(UniformLaplacian::Create(broken).ok());
}

}  // namespace
}  // namespace facetune
