// The uniform Laplacian smoothing loss of PyTorch3D
// (pytorch3d.loss.mesh_laplacian_smoothing, method="uniform"), on plain
// arrays, for a batch of meshes that share one topology.
//
// With N(i) the distinct edge neighbours of vertex i (edges of the faces) and
// deg(i) = |N(i)|, L x_i = (1/deg(i)) sum_{j in N(i)} x_j - x_i (for an
// isolated vertex, deg 0, L x_i = -x_i, as in PyTorch3D). The loss of one
// mesh is the mean over its vertices of |L x_i| (Euclidean norm); the batch
// loss is the mean over the batch.
//
// Thread-safety: immutable after Create; concurrent calls are safe. Units:
// the loss is in the positions' units (millimetres for facetune data).
#ifndef FACETUNE_CORE_TOPOLOGY_LAPLACIAN_H_
#define FACETUNE_CORE_TOPOLOGY_LAPLACIAN_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/mesh/mesh.h"
#include "core/topology/sparse_op.h"

namespace facetune {

class UniformLaplacian {
 public:
  // Neighbour lists of `mesh` (only its faces are used; they must have
  // indices in [0, V) and distinct corners: InvalidArgument otherwise).
  static absl::StatusOr<UniformLaplacian> Create(const Mesh& mesh);

  int64_t num_vertices() const {
    return static_cast<int64_t>(offsets_.size()) - 1;
  }
  // CSR neighbour lists: the neighbours of i are
  // neighbors()[offsets()[i] .. offsets()[i + 1]), ascending.
  const std::vector<int32_t>& offsets() const { return offsets_; }  // [V + 1]
  const std::vector<int32_t>& neighbors() const { return neighbors_; }

  // The loss of a batch. `positions` is [batch, V, 3] float32, contiguous
  // (size batch * V * 3). InvalidArgument if the size is not a positive
  // multiple of V * 3.
  absl::StatusOr<double> LossFlat(absl::Span<const float> positions) const;
  // Same for a batch given as one Positions ([V, 3]) per mesh; InvalidArgument
  // if the batch is empty or a mesh has the wrong vertex count.
  absl::StatusOr<double> Loss(const std::vector<Positions>& batch) const;

  // L as a (V, V) operator: -1 on the diagonal, 1/deg(i) at (i, j in N(i)).
  SparseOp AsSparseOp() const;

 private:
  UniformLaplacian() = default;
  static absl::StatusOr<UniformLaplacian> CreateOrThrow(const Mesh& mesh);
  double MeshLoss(const float* xyz) const;

  std::vector<int32_t> offsets_;
  std::vector<int32_t> neighbors_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_LAPLACIAN_H_
