// Non-rigid ICP: a source mesh deforms onto a target surface, coarse to
// fine in stiffness as in Amberg, Romdhani and Vetter's optimal-step NICP
// (CVPR 2007), but with one displacement per vertex where they use one
// affine transform. For each stiffness alpha of a decreasing schedule it
// minimizes
//   |W (S + U - P)|^2 + alpha^2 |M U|^2
// over U ([n, 3], the displacement from the source positions S): P each
// vertex's closest point on the target, W its weight, M the source's
// edge-vertex incidence (|M U|^2 = the sum over edges of |u_a - u_b|^2, a
// membrane on the displacement). For each alpha the closest points are found
// again `iterations` times; each step is one sparse [n, n] solve with three
// right-hand sides (Eigen's SimplicialLDLT, the pattern analysed once).
// Why displacements (docs/registration.md, "Choices"): on the registration
// benchmark's validation heads they register a little closer than affine
// transforms (0.950 against 0.970 mm at 10k vertices) in a ninth of the
// time (0.24 s against 2.2 s: 6,706 scalar unknowns against 26,824), and
// the membrane keeps the face near the shape prior it starts from.
//
// Correspondences are rejected (weight 0) when the closest point is farther
// than max_distance, lies on the target's boundary (a boundary edge or
// vertex: the vertex is beyond a cropped scan's edge, which would pull the
// face outward), or its triangle's
// normal is more than max_normal_angle from the vertex's normal; the
// stiffness then carries those vertices. A vertex on the source's own
// boundary matches the target's boundary instead when that is near
// (max_boundary_match_distance). Units are the meshes' (the
// registration works in the template's mm).
#ifndef FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_
#define FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/topology/closest_point.h"

namespace facetune {

struct NicpOptions {
  // alpha, decreasing; down to 0.1 so that the face reaches the surface
  // (mean residual ~0.01 mm on the unit tests' face)
  std::vector<double> stiffness = {50, 20, 10, 5, 2, 1, 0.5, 0.2, 0.1};
  int iterations = 2;         // closest-point rounds per alpha
  double max_distance = 5.0;  // mesh units
  double max_normal_angle_deg = 60.0;
  // A source vertex on the source's boundary (an eye's or the mouth's rim,
  // the face's edge) matches the closest point of the boundary of the
  // target's largest connected part when that is at most this far (mesh
  // units; 0: never) and its triangle faces within max_normal_angle of
  // the vertex's normal, and is kept:
  // rim to rim is the one boundary correspondence that is right. Farther
  // (a cropped edge, a watertight head) it matches the surface as any
  // vertex does. 2: chosen on eval-register's validation heads
  // (docs/registration.md "Choices").
  double max_boundary_match_distance = 2.0;
};

// The target as NICP queries it: its triangle tree, triangle normals and
// where its boundary is. Build once per target.
struct NicpTarget {
  explicit NicpTarget(const Mesh& target);
  // Whether a closest point of this target lies on its boundary: on a
  // boundary edge or at a boundary vertex (the query is beyond the
  // surface's edge, not above it).
  bool OnBoundary(const SurfacePoint& p) const;

  TriangleTree tree;
  Positions positions;  // the target's, [V, 3]
  Triangles triangles;  // the target's, [F, 3]
  std::vector<Eigen::Vector3d> face_normals;
  // Per triangle, whether edge k (corner k to corner k + 1) is on the
  // boundary (in one triangle only); per vertex, whether it is on one.
  std::vector<std::array<bool, 3>> boundary_edges;
  std::vector<bool> boundary_vertex;
  // The boundary edges of the largest connected part as (triangle, k):
  // edge k of that triangle, and the unit direction from it into its
  // triangle, perpendicular to it.
  std::vector<std::pair<int64_t, int>> boundary_edge_list;
  std::vector<Eigen::Vector3d> boundary_inward;

  // The closest point to `q` of the boundary edges whose inward direction
  // is within 90 degrees of `inward` (face -1 when there is none).
  SurfacePoint ClosestOnBoundary(const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& inward) const;
};

// The closest target point of each position and whether it is kept (the
// rejection rules above), [n] each.
struct Matches {
  std::vector<SurfacePoint> points;
  Eigen::VectorXd weight;  // 0 or 1
  std::vector<bool> rim;   // matched to the target's boundary (rim to rim)
};
// `rim_inward` ([n, 3] or empty; RimInward): which positions are on the
// source's boundary and which way its surface lies from them
// (max_boundary_match_distance above).
Matches MatchToTarget(const Positions& positions, const Positions& normals,
                      const NicpTarget& target, const NicpOptions& options,
                      const Positions& rim_inward = {});

// For each vertex on a mesh's boundary (an edge of one triangle only), the
// unit direction from it into the surface, across its boundary edges; zero
// for the other vertices. [V, 3]. A rim matches a rim whose surface lies
// on the same side (an upper lip's rim is not the lower lip's).
Positions RimInward(const Mesh& mesh);

// The source deformed onto the target ([n, 3], the source's vertex order).
// `vertex_weight` ([n], >= 0; empty: all 1) scales each vertex's data term
// (0: carried by the stiffness alone). InvalidArgument for a source without
// edges, an empty, non-positive or increasing stiffness schedule, fewer
// than one iteration or a bad weight vector; Internal when the solve fails.
// A connected part of the source that matches nothing (weight 0 throughout)
// keeps its positions.
absl::StatusOr<Positions> NonRigidIcp(
    const Mesh& source, const NicpTarget& target, const NicpOptions& options,
    const Eigen::VectorXd& vertex_weight = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_NONRIGID_ICP_H_
