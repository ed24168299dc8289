// Spiral sequences as SpiralNet++ builds them (Gong et al. 2019,
// sw-gong/spiralnet_plus utils/generate_spiral_seq.py), for spiral
// convolutions over a mesh of fixed topology.
//
// For each vertex v the sequence is: v itself; its 1-ring in OpenMesh
// vertex-vertex circulator order (clockwise, starting at v's stored outgoing
// halfedge, with the halfedge mesh built by adding vertices and then faces in
// file order, as openmesh-python does); then ring after ring, where each ring
// walks the previous ring in order and, around each of its vertices, takes
// the new neighbours that come after a neighbour on the previous ring, then
// the ones before it. The sequence is cut to length * dilation entries and
// every dilation-th entry is kept. No padding. Only when v's connected
// component has no more vertices and the sequence is still short is it
// filled with the nearest other vertices by 3D distance (ties by lower
// index); the reference replaces the whole sequence by the k nearest
// vertices in that case, which would break "starts with v, then its ring".
//
// Deterministic: same mesh, same result. Thread-safety: free functions over
// values; safe to call concurrently.
#ifndef FACETUNE_CORE_TOPOLOGY_SPIRAL_H_
#define FACETUNE_CORE_TOPOLOGY_SPIRAL_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

struct MeshHierarchy;  // core/topology/hierarchy.h

struct SpiralOptions {
  // Number of entries per vertex (SpiralNet++ and FaceTuneGAN use 9).
  int length = 9;
  // Keep every dilation-th vertex of a length * dilation sequence (1: none
  // skipped).
  int dilation = 1;
};

// [V, L] int32, row-major, L = SpiralOptions::length.
using SpiralIndices =
    Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Spirals {
  int length = 0;         // L
  int dilation = 1;       // as in SpiralOptions
  SpiralIndices indices;  // [V, L] int32; row v starts with v; distinct
                          // entries in [0, V)

  int64_t num_vertices() const { return indices.rows(); }
};

// Exact equality of options and indices.
bool SpiralsEqual(const Spirals& a, const Spirals& b);

// Spirals of every vertex of `mesh`. Errors (InvalidArgument): the mesh fails
// ValidateMesh; a face cannot be added to a halfedge mesh (non-manifold;
// the message names the face); length < 1 or dilation < 1; fewer than
// length * dilation vertices in the mesh.
absl::StatusOr<Spirals> ComputeSpirals(const Mesh& mesh,
                                       const SpiralOptions& options = {});

// Spirals of every level of a hierarchy, level 0 (its input) first, with the
// same options for all. Same errors as ComputeSpirals, prefixed with the
// level.
absl::StatusOr<std::vector<Spirals>> ComputeHierarchySpirals(
    const MeshHierarchy& hierarchy, const SpiralOptions& options = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_SPIRAL_H_
