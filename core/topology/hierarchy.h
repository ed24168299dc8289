// The CoMA mesh hierarchy (Ranjan et al. 2018, mesh_sampling.py): repeated
// quadric-error decimation by vertex removal, with the sparse down- and
// up-sampling operators between consecutive levels.
//
// Decimation: every vertex gets the sum of the (unweighted, unit-normal)
// plane quadrics of its faces; the cheapest edge collapse is taken first,
// where collapsing edge (a, b) onto b costs (Q_a + Q_b)(p_b) and each edge
// is collapsed onto its endpoint of lower cost. Surviving vertices keep their
// positions exactly (no new positions); the kept vertex inherits Q_a + Q_b.
// A collapse is rejected when it would make the mesh non-manifold (link
// condition), move a boundary vertex into the interior, make a face
// degenerate, or turn a face's normal by more than
// max_normal_deviation_degrees away from the normal it had in the finer
// level (90: no face ends up flipped against the face it came from). Each level
// keeps ceil(V / factor) vertices of the level before it (6,706 -> 1,677 -> 420
// -> 105 -> 27 for the ICT face).
//
// Implementation: OpenMesh's DecimaterT (an updatable heap holding, per
// vertex, its cheapest legal outgoing halfedge collapse) with two custom
// modules, the CoMA quadric and the normal check above. Differences from
// CoMA's qslim_decimator_transformer: CoMA checks no legality at all (it may
// create non-manifold edges and flipped faces, which OpenMesh cannot
// represent); vertices of the input that no face uses are dropped at level 1,
// as CoMA does. Ties in cost are broken by OpenMesh's heap order, which is
// deterministic for a given mesh.
//
// Operators between a fine level (V_f vertices) and the next coarser one
// (V_c vertices):
//   down: (V_c, V_f), coarse vertex j = fine vertex k_j (one 1 per row).
//   up:   (V_f, V_c), fine vertex i = the barycentric weights of its closest
//         point on the coarse mesh (Ericson; up to 3 non-negative weights
//         summing to 1); a surviving vertex maps exactly onto itself, so
//         down * up is the identity on coarse vertices.
//
// Measured on the ICT face (6,706 vertices, ~271 mm across; Release build,
// 2-core machine): 0.2-0.3 s to build; 26,534 vertices 0.9-1.3 s. Distance from
// a fine vertex to its up-sampled position, mean / max in mm, per level:
// 0.070 / 3.17, 0.291 / 1.96, 1.16 / 6.72, 4.37 / 22.5 (hierarchy_test
// asserts bounds ~30% above these).
//
// Units: the mesh's (millimetres for facetune data). Thread-safety: free
// functions over values; safe to call concurrently.
#ifndef FACETUNE_CORE_TOPOLOGY_HIERARCHY_H_
#define FACETUNE_CORE_TOPOLOGY_HIERARCHY_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/topology/sparse_op.h"

namespace facetune {

struct HierarchyOptions {
  // Number of coarser levels to build below the input mesh.
  int levels = 4;
  // Vertex-count reduction per level: a level keeps ceil(V / factor)
  // vertices of the one before. Must be >= 1 (1 copies the mesh).
  int factor = 4;
  // A collapse is rejected if it would leave a face around it turned by
  // this much or more from that face's normal in the finer level, in
  // degrees (90: reject flips). In (0, 180].
  float max_normal_deviation_degrees = 90.0f;
};

struct HierarchyLevel {
  // The coarse mesh: surviving vertices in ascending order of their index in
  // the finer level, faces left after the collapses (no degenerate faces),
  // in the order of the finer level's faces they came from.
  Mesh mesh;
  // [V_coarse] int32: index in the finer level of each coarse vertex.
  std::vector<int32_t> kept;
  // [F_coarse] int32: the finer-level face each coarse face is (ascending).
  std::vector<int32_t> face_origin;
  SparseOp down;  // (V_coarse, V_fine), values 1
  SparseOp up;    // (V_fine, V_coarse), barycentric weights
};

struct MeshHierarchy {
  int factor = 4;  // as in HierarchyOptions
  Mesh input;      // level 0: the mesh given to BuildHierarchy
  // levels[l] is level l + 1; its operators map from/to level l (levels[l -
  // 1].mesh, or `input` for l = 0).
  std::vector<HierarchyLevel> levels;

  // Level l's mesh, l in [0, levels.size()]; 0 is the input.
  const Mesh& MeshAt(size_t l) const {
    return l == 0 ? input : levels[l - 1].mesh;
  }
};

// Exact equality of every mesh, index list and operator.
bool HierarchiesEqual(const MeshHierarchy& a, const MeshHierarchy& b);

// Builds `options.levels` coarser levels below `mesh`. Errors
// (InvalidArgument): levels < 0 or factor < 1; the mesh fails ValidateMesh or
// is not manifold (the message names the face); FailedPrecondition when the
// legal collapses run out before a level reaches its vertex count (the
// message gives the level, the count reached and the target).
absl::StatusOr<MeshHierarchy> BuildHierarchy(
    const Mesh& mesh, const HierarchyOptions& options = {});

// One level: decimates `fine` to `target` vertices and computes the
// operators. Same errors as BuildHierarchy.
absl::StatusOr<HierarchyLevel> DecimateLevel(const Mesh& fine, int64_t target);

// The up operator alone: each vertex of `fine` as barycentric weights of its
// closest point on `coarse`; rows listed in `exact` (fine index -> coarse
// index, or -1) are mapped exactly onto that coarse vertex. `coarse` must
// have at least one face.
SparseOp ClosestPointUpsampler(const Mesh& fine, const Mesh& coarse,
                               const std::vector<int32_t>& exact);

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_HIERARCHY_H_
