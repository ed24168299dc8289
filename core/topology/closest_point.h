// Closest points on a triangle mesh: Ericson's point-triangle algorithm
// (Real-Time Collision Detection, 5.1.5) with exact barycentric weights, and
// an AABB tree over a mesh's triangles for nearest-surface queries.
//
// Units are the mesh's. Thread-safety: a built TriangleTree is immutable;
// concurrent Closest() calls are safe.
#ifndef FACETUNE_CORE_TOPOLOGY_CLOSEST_POINT_H_
#define FACETUNE_CORE_TOPOLOGY_CLOSEST_POINT_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/mesh/mesh.h"

namespace facetune {

// Barycentric weights (u, v, w) of the point of triangle (a, b, c) closest to
// p: the point is u a + v b + w c, u, v, w >= 0, u + v + w = 1. A point in a
// vertex region gets exactly one weight 1; on an edge, exactly one weight 0.
// Degenerate (zero-area) triangles are handled as their closest edge.
Eigen::Vector3d ClosestPointBarycentric(const Eigen::Vector3d& p,
                                        const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b,
                                        const Eigen::Vector3d& c);

struct SurfacePoint {
  int64_t face = -1;            // triangle index in the mesh
  Eigen::Vector3d barycentric;  // weights of the triangle's 3 corners
  Eigen::Vector3d point;        // the closest point
  double squared_distance = 0;  // |query - point|^2
};

// Bounding-volume hierarchy over the triangles of a mesh, positions in
// double. Keeps a reference to nothing: the mesh may go away after building.
class TriangleTree {
 public:
  // `mesh` must have valid indices (ValidateMesh) and at least one face.
  explicit TriangleTree(const Mesh& mesh);

  // Nearest point on the surface; ties keep the first triangle found, which
  // is deterministic for a given mesh.
  SurfacePoint Closest(const Eigen::Vector3d& query) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int32_t left = -1;  // child index, or -1 for a leaf
    int32_t right = -1;
    int32_t begin = 0;  // leaf: range into order_
    int32_t end = 0;
  };
  int32_t Build(int32_t begin, int32_t end, std::vector<Eigen::Vector3d>* c);

  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Matrix<int32_t, 3, 1>> triangles_;
  std::vector<int32_t> order_;  // triangle ids, grouped by leaf
  std::vector<Node> nodes_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_CLOSEST_POINT_H_
