// Half-edge-collapse decimation (OpenMesh's Decimater): the shortest edge
// first, each collapse removing one vertex and keeping the other where it
// is, refused when it would flip a triangle's normal or make a sliver, so
// that the result is a near-uniform mesh whose every vertex is a vertex of
// the input, at its exact position. Used to build meshes of other
// triangulations on a known surface (core/data/user_head_benchmark.h).
#ifndef FACETUNE_CORE_TOPOLOGY_DECIMATE_H_
#define FACETUNE_CORE_TOPOLOGY_DECIMATE_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

struct Decimated {
  Mesh mesh;
  std::vector<int32_t> kept;  // mesh vertex i is input vertex kept[i]
};

// Decimates `mesh` (manifold triangles) to about `target_vertices` (fewer
// collapses when no legal one is left). InvalidArgument for a mesh OpenMesh
// cannot build or a target that is not in [3, num_vertices()].
absl::StatusOr<Decimated> Decimate(const Mesh& mesh, int64_t target_vertices);

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_DECIMATE_H_
