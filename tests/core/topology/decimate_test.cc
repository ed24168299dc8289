// core/topology/decimate.h on a grid: the vertex count reached, every kept
// vertex at its input position, a valid mesh; bad targets refused.
#include "core/topology/decimate.h"

#include "core/mesh/validate.h"
#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"

namespace facetune {
namespace {

TEST(DecimateTest, KeepsInputVerticesWhereTheyAre) {
  Mesh grid = testing::Grid(30);  // 900 vertices
  // A curved sheet, so that flips and slivers can happen.
  for (int64_t v = 0; v < grid.num_vertices(); ++v) {
    grid.positions(v, 2) = 0.02f * grid.positions(v, 0) * grid.positions(v, 1);
  }
  auto d = Decimate(grid, 300);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_LE(d->mesh.num_vertices(), 310);
  EXPECT_GE(d->mesh.num_vertices(), 250);
  ASSERT_EQ(d->kept.size(), static_cast<size_t>(d->mesh.num_vertices()));
  for (size_t i = 0; i < d->kept.size(); ++i) {
    ASSERT_EQ(d->mesh.positions.row(i), grid.positions.row(d->kept[i]));
  }
  EXPECT_TRUE(ValidateMesh(d->mesh).ok());
  EXPECT_GT(d->mesh.num_faces(), 400);
}

TEST(DecimateTest, RefusesTargetsOutOfRange) {
  const Mesh grid = testing::Grid(5);
  EXPECT_EQ(Decimate(grid, 2).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Decimate(grid, 26).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune
