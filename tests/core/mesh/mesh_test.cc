#include "core/mesh/mesh.h"

#include <set>

#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

Mesh TwoTriangles() {
  Mesh m;
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.triangles.resize(2, 3);
  m.triangles << 0, 1, 2, 0, 2, 3;
  return m;
}

TEST(MeshTest, SubdivideMidpointKeepsOriginalsAndSharesEdges) {
  const Mesh m = TwoTriangles();
  const Mesh s = SubdivideMidpoint(m);
  // 4 vertices + 5 edges (the diagonal is shared).
  ASSERT_EQ(s.num_vertices(), 9);
  ASSERT_EQ(s.num_faces(), 8);
  EXPECT_EQ(s.positions.topRows(4), m.positions);
  // First new vertex is the midpoint of edge (0,1).
  EXPECT_EQ(s.positions.row(4), Eigen::RowVector3f(0.5f, 0, 0));
  std::set<int32_t> used;
  for (int64_t f = 0; f < s.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) used.insert(s.triangles(f, k));
  }
  EXPECT_EQ(used.size(), 9u);
}

TEST(MeshTest, SubdividedIctIsFaceScapeSized) {
  const Mesh& s = testing::IctSubdivided();
  EXPECT_EQ(s.num_faces(), 4 * testing::IctNeutral().num_faces());
  EXPECT_GT(s.num_vertices(), 26000);
  EXPECT_LT(s.num_vertices(), 27000);
}

TEST(MeshTest, MaxVertexDistanceAndEquality) {
  Mesh a = TwoTriangles();
  Mesh b = a;
  EXPECT_TRUE(MeshesEqual(a, b));
  EXPECT_EQ(MaxVertexDistance(a.positions, b.positions), 0.0);
  b.positions(2, 1) += 3.0f;
  b.positions(3, 0) += 4.0f;
  EXPECT_FALSE(MeshesEqual(a, b));
  EXPECT_DOUBLE_EQ(MaxVertexDistance(a.positions, b.positions), 4.0);
  EXPECT_NEAR(BoundingBoxDiagonal(a.positions), std::sqrt(2.0), 1e-6);
}

TEST(MeshTest, VertexNormalsPointOutOfTheFace) {
  const Mesh& mesh = testing::IctNeutral();
  const Positions normals = VertexNormals(mesh);
  ASSERT_EQ(normals.rows(), mesh.num_vertices());
  // The vertex nearest the camera (nose tip) faces +z.
  Eigen::Index tip = 0;
  mesh.positions.col(2).maxCoeff(&tip);
  EXPECT_GT(normals(tip, 2), 0.7f);
  EXPECT_NEAR(normals.row(tip).norm(), 1.0f, 1e-5f);
}

TEST(MeshTest, VertexNormalsSkipBadTrianglesAndZeroLoneVertices) {
  Mesh mesh;
  mesh.positions.resize(4, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 5, 5, 5;
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 1, 2, 0, 1, 9;  // the second is out of range
  const Positions n = VertexNormals(mesh);
  for (int v = 0; v < 3; ++v) EXPECT_FLOAT_EQ(n(v, 2), 1.0f) << v;
  EXPECT_EQ(n.row(3).norm(), 0.0f);
}

}  // namespace
}  // namespace facetune
