// Optimal-step non-rigid ICP (Amberg, Romdhani and Vetter, CVPR 2007): a
// source mesh deforms onto a target surface by one affine transform per
// source vertex, X ([4n, 3]), minimizing
//   alpha^2 |(M (x) G) X|^2 + |W (D X - U)|^2
// for a decreasing stiffness alpha: M the source's edge-vertex incidence, G
// = diag(1, 1, 1, gamma), D the source vertices in homogeneous rows, U each
// vertex's closest point on the target and W its weight. For each alpha the
// closest points are found again `iterations` times; each step is one sparse
// linear solve (Eigen's SimplicialLDLT, the pattern analysed once).
//
// Correspondences are rejected (weight 0) when the closest point is farther
// than max_distance, lies on a triangle that touches the target's boundary
// (a cropped scan's edge would pull the face outward), or its triangle's
// normal is more than max_normal_angle from the vertex's normal; the
// stiffness then carries those vertices. Units are the meshes' (the
// registration works in the template's mm).
#ifndef FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_
#define FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/topology/closest_point.h"

namespace facetune {

struct NicpOptions {
  std::vector<double> stiffness = {50, 20, 10, 5, 2};  // alpha, decreasing
  int iterations = 2;         // closest-point rounds per alpha
  double gamma = 1.0;         // weight of translation in the stiffness
  double max_distance = 5.0;  // mesh units
  double max_normal_angle_deg = 60.0;
};

// The target as NICP queries it: its triangle tree, triangle normals and
// which triangles touch its boundary. Build once per target.
struct NicpTarget {
  explicit NicpTarget(const Mesh& target);
  TriangleTree tree;
  std::vector<Eigen::Vector3d> face_normals;
  std::vector<bool> touches_boundary;  // per triangle
};

// The closest target point of each position and whether it is kept (the
// rejection rules above), [n] each.
struct Matches {
  std::vector<SurfacePoint> points;
  Eigen::VectorXd weight;  // 0 or 1
};
Matches MatchToTarget(const Positions& positions, const Positions& normals,
                      const NicpTarget& target, const NicpOptions& options);

// The source deformed onto the target ([n, 3], the source's vertex order).
// `vertex_weight` ([n], >= 0; empty: all 1) scales each vertex's data term
// (0: carried by the stiffness alone). InvalidArgument for a source without
// edges, an increasing stiffness or a bad weight vector; Internal when the
// solve fails.
absl::StatusOr<Positions> NonRigidIcp(
    const Mesh& source, const NicpTarget& target, const NicpOptions& options,
    const Eigen::VectorXd& vertex_weight = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_
