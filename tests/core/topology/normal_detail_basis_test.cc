#include "core/topology/normal_detail_basis.h"

#include <algorithm>
#include <cmath>

#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"

namespace facetune {
namespace {

TEST(NormalDetailBasisTest, EachFunctionIsAGaussianAlongTheNormals) {
  const Mesh grid = testing::Grid(11);  // z = 0 plane: normals along z
  auto basis = NormalDetailBasis(grid, 4, /*sd=*/2.0);
  ASSERT_TRUE(basis.ok()) << basis.status();
  ASSERT_EQ(basis->rows(), 3 * 121);
  ASSERT_EQ(basis->cols(), 4);
  for (int j = 0; j < 4; ++j) {
    // No tangential part; the peak, 1, at the centre.
    double peak = 0;
    for (int64_t i = 0; i < 121; ++i) {
      EXPECT_EQ((*basis)(3 * i, j), 0.0);
      EXPECT_EQ((*basis)(3 * i + 1, j), 0.0);
      peak = std::max(peak, std::abs((*basis)(3 * i + 2, j)));
    }
    EXPECT_NEAR(peak, 1.0, 1e-12);
  }
  // The first centre is vertex 0 at (0, 0); vertex 4, at (4, 0), is two sds
  // away: exp(-4^2 / (2 * 2^2)).
  EXPECT_NEAR(std::abs((*basis)(3 * 0 + 2, 0)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs((*basis)(3 * 4 + 2, 0)), std::exp(-2.0), 1e-12);
  // The second is the vertex farthest from it: the opposite corner (10, 10).
  EXPECT_NEAR(std::abs((*basis)(3 * 120 + 2, 1)), 1.0, 1e-12);
}

TEST(NormalDetailBasisTest, BadArgumentsAreRefused) {
  const Mesh grid = testing::Grid(3);
  EXPECT_EQ(NormalDetailBasis(grid, 0, 1.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(NormalDetailBasis(grid, 10, 1.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(NormalDetailBasis(grid, 2, 0.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  Mesh points = grid;
  points.triangles.resize(0, 3);
  EXPECT_EQ(NormalDetailBasis(points, 2, 1.0).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune
