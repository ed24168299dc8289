// The one plain mesh type of facetune, and small free functions over it.
//
// A Mesh is a triangle mesh with a fixed vertex order: vertex i of a file is
// row i of `positions`, always. Faces are triangles; polygons read from files
// are fan-triangulated, (a,b,c,d) -> (a,b,c), (a,c,d). Units are whatever the
// source used; facetune's data and models use millimetres.
//
// Thread-safety: a Mesh is a value type; concurrent reads are safe.
#ifndef FACETUNE_CORE_MESH_MESH_H_
#define FACETUNE_CORE_MESH_MESH_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace facetune {

// [V, 3] float32, row-major: contiguous x0 y0 z0 x1 y1 z1 ... so that a
// tensor or a Draco attribute can view it without a copy.
using Positions = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
// [F, 3] int32, row-major: vertex indices of each triangle, counter-clockwise.
using Triangles = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  Positions positions;  // [V, 3] float32
  Triangles triangles;  // [F, 3] int32, each in [0, V)

  int64_t num_vertices() const { return positions.rows(); }
  int64_t num_faces() const { return triangles.rows(); }
};

// One blendshape of a rig: its name and the whole face making it.
struct RigShape {
  std::string name;     // unique within a rig, non-empty
  Positions positions;  // [V, 3] float32, the rig's topology
};

// Exact equality of positions (bitwise float compare) and triangles.
bool MeshesEqual(const Mesh& a, const Mesh& b);

// Rotates each triangle to start at its smallest index (orientation kept)
// and sorts the triangles, so that a face set has one representation.
void CanonicalizeFaces(Triangles* triangles);

// The same triangles, in any order and rotation (orientation counts).
bool SameTriangles(const Triangles& a, const Triangles& b);

// The connected component of each vertex (vertices sharing a triangle are
// connected), numbered from 0 in order of each component's first vertex;
// `count` receives how many there are. [V].
std::vector<int> ConnectedComponents(const Mesh& mesh, int* count);

// The vertices of the component with the most vertices, ascending.
std::vector<int> LargestComponent(const Mesh& mesh);

// Largest Euclidean distance between corresponding vertices of a and b, in the
// meshes' units. Requires a.num_vertices() == b.num_vertices().
double MaxVertexDistance(const Positions& a, const Positions& b);

// Axis-aligned bounding box diagonal length; 0 for an empty mesh.
double BoundingBoxDiagonal(const Positions& positions);

// Area-weighted per-vertex normals (sum of the unnormalised face normals of
// the triangles around each vertex, normalised); zero for vertices in no
// non-degenerate triangle. Out-of-range triangles are skipped. [V, 3].
Positions VertexNormals(const Mesh& mesh);

// One step of 1-to-4 midpoint subdivision: every edge gets a new vertex at its
// midpoint (appended after the original vertices, in order of first
// appearance over the triangle list) and every triangle becomes four. Original
// vertices keep their indices. Used to build FaceScape-sized test meshes.
// When `parents` is given, it receives the two end vertices of each new
// vertex's edge (new vertex num_vertices() + i: (*parents)[i]).
Mesh SubdivideMidpoint(const Mesh& mesh,
                       std::vector<std::array<int32_t, 2>>* parents = nullptr);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_MESH_H_
