#include "core/topology/spiral.h"

#include <set>
#include <string>
#include <vector>

#include "core/topology/hierarchy.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<int32_t> Row(const Spirals& s, int v) {
  return std::vector<int32_t>(s.indices.row(v).data(),
                              s.indices.row(v).data() + s.indices.cols());
}

// The 3x3 grid (see test_meshes.h), worked by hand. Vertex 4 at (1, 1) has
// the ring 0 1 3 5 7 8; OpenMesh's clockwise circulator starts at 8 there,
// giving 8 5 1 0 3 7; the next ring walks that ring: around 5 (circulator
// 2 1 4 8) the new vertex 2 comes before 1, the first ring vertex, so it is
// taken in the second pass; around 3 (0 4 7 6) 6 comes after 7.
TEST(SpiralTest, GridInteriorVertexByHand) {
  ASSERT_OK_AND_ASSIGN(s, ComputeSpirals(testing::Grid(3)));
  EXPECT_EQ(s.length, 9);
  EXPECT_EQ(s.indices.rows(), 9);
  EXPECT_EQ(s.indices.cols(), 9);
  EXPECT_THAT(Row(s, 4), ElementsAre(4, 8, 5, 1, 0, 3, 7, 2, 6));
}

// Vertex 5 at (2, 1), on the boundary: the circulator starts at the
// outgoing boundary halfedge 5->2: ring 2 1 4 8. Next ring: around 1
// (circulator 0 4 5 2) 0 comes before 4, so the second pass takes it;
// around 4 (8 5 1 0 3 7) 3 and 7 follow 8. 5 + 3 < 9 entries, so one more
// ring: 6.
TEST(SpiralTest, GridBoundaryVertexByHand) {
  ASSERT_OK_AND_ASSIGN(s, ComputeSpirals(testing::Grid(3)));
  EXPECT_THAT(Row(s, 5), ElementsAre(5, 2, 1, 4, 8, 0, 3, 7, 6));
}

// A far-away lone triangle runs out of vertices after its ring: the rest
// is filled with the nearest grid vertices by distance.
TEST(SpiralTest, ExhaustedComponentFilledByNearest) {
  Mesh m = testing::Grid(3);
  m.positions.conservativeResize(12, 3);
  m.positions.row(9) << 10, 0, 0;
  m.positions.row(10) << 11, 0, 0;
  m.positions.row(11) << 10, 1, 0;
  m.triangles.conservativeResize(m.num_faces() + 1, 3);
  m.triangles.row(m.num_faces() - 1) << 9, 10, 11;
  ASSERT_OK_AND_ASSIGN(s, ComputeSpirals(m));
  // Ring of 9: 11 10. Nearest to (10, 0, 0): 2 (8), 5, 8, 1, 4, 7.
  EXPECT_THAT(Row(s, 9), ElementsAre(9, 11, 10, 2, 5, 8, 1, 4, 7));
  // The grid itself is unchanged by the extra component.
  EXPECT_THAT(Row(s, 4), ElementsAre(4, 8, 5, 1, 0, 3, 7, 2, 6));
}

TEST(SpiralTest, DilationKeepsEveryNthOfTheLongerSequence) {
  const Mesh m = testing::Grid(5);
  SpiralOptions plain;
  plain.length = 8;
  SpiralOptions dilated;
  dilated.length = 4;
  dilated.dilation = 2;
  ASSERT_OK_AND_ASSIGN(a, ComputeSpirals(m, plain));
  ASSERT_OK_AND_ASSIGN(b, ComputeSpirals(m, dilated));
  ASSERT_EQ(b.indices.cols(), 4);
  EXPECT_EQ(b.dilation, 2);
  for (int v = 0; v < m.num_vertices(); ++v) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(b.indices(v, k), a.indices(v, 2 * k)) << v << " " << k;
    }
  }
}

TEST(SpiralTest, RejectsBadOptionsAndSmallMeshes) {
  SpiralOptions o;
  o.length = 0;
  EXPECT_FALSE(ComputeSpirals(testing::Grid(3), o).ok());
  o.length = 5;
  o.dilation = 2;  // 10 > 9 vertices
  const auto s = ComputeSpirals(testing::Grid(3), o);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.status().message()),
              HasSubstr("exceeds the vertex count"));
}

TEST(SpiralTest, NonManifoldFaceIsNamed) {
  SpiralOptions o;
  o.length = 3;
  const auto s = ComputeSpirals(testing::NonManifoldFin(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.status().message()), HasSubstr("face 2 (0, 1, 4)"));
}

TEST(SpiralTest, IctEveryVertex) {
  const Mesh& ict = testing::IctNeutral();
  ASSERT_OK_AND_ASSIGN(s, ComputeSpirals(ict));
  ASSERT_EQ(s.indices.rows(), ict.num_vertices());
  ASSERT_EQ(s.indices.cols(), 9);
  std::vector<std::set<int32_t>> ring(ict.num_vertices());
  for (int64_t f = 0; f < ict.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ring[ict.triangles(f, k)].insert(ict.triangles(f, (k + 1) % 3));
      ring[ict.triangles(f, (k + 1) % 3)].insert(ict.triangles(f, k));
    }
  }
  for (int v = 0; v < ict.num_vertices(); ++v) {
    const std::vector<int32_t> row = Row(s, v);
    ASSERT_EQ(row[0], v);
    ASSERT_EQ(std::set<int32_t>(row.begin(), row.end()).size(), row.size())
        << "vertex " << v;
    const size_t deg = ring[v].size();
    const size_t k = std::min(deg, row.size() - 1);
    const std::set<int32_t> first(row.begin() + 1, row.begin() + 1 + k);
    if (deg < row.size()) {
      ASSERT_EQ(first, ring[v]) << "vertex " << v;
    } else {
      for (int32_t x : first) ASSERT_TRUE(ring[v].count(x)) << "vertex " << v;
    }
  }
  ASSERT_OK_AND_ASSIGN(again, ComputeSpirals(ict));
  EXPECT_TRUE(SpiralsEqual(s, again));
}

// Every coarse level of the ICT hierarchy is manifold enough for OpenMesh
// and gets valid spirals.
TEST(SpiralTest, IctHierarchyLevels) {
  ASSERT_OK_AND_ASSIGN(h, BuildHierarchy(testing::IctNeutral()));
  ASSERT_OK_AND_ASSIGN(all, ComputeHierarchySpirals(h));
  ASSERT_EQ(all.size(), 5u);
  for (size_t l = 0; l < all.size(); ++l) {
    const Spirals& s = all[l];
    ASSERT_EQ(s.num_vertices(), h.MeshAt(l).num_vertices());
    for (int v = 0; v < s.num_vertices(); ++v) {
      const std::vector<int32_t> row = Row(s, v);
      ASSERT_EQ(row[0], v);
      ASSERT_EQ(std::set<int32_t>(row.begin(), row.end()).size(), row.size());
    }
  }
}

}  // namespace
}  // namespace facetune
