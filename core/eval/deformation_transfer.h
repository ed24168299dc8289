// Deformation transfer (Sumner & Popovic, SIGGRAPH 2004), the baseline the
// FaceTuneGAN paper compares against: carry the deformation source_reference
// -> source_deformed of one face onto another face, target_reference, all on
// one topology (so the triangle correspondence is the identity).
//
// Method (as in the paper, with the per-triangle 4th vertex as unknowns):
//   * Each triangle (v1, v2, v3) gets a 4th vertex
//       v4 = v1 + (v2 - v1) x (v3 - v1) / sqrt(|(v2 - v1) x (v3 - v1)|)
//     and the frame V = [v2 - v1, v3 - v1, v4 - v1] (3x3).
//   * Source deformation gradients Q_j = V1_j V0_j^-1 (source deformed frame
//     times inverse source reference frame).
//   * Target unknowns x: the V target vertices plus one 4th vertex per
//     triangle. The target gradient T_j(x) = Vx_j V_j^-1, with V_j the frame
//     of the target reference, is linear in x. Solve
//       min_x  sum_j w_j || Q_j - T_j(x) ||_F^2
//     (w_j = 1, the paper's objective; or area weighted, see Options). The
//     three coordinates decouple and share one matrix A, so the normal
//     equations A^T A x = A^T q are factored once in Create (SimplicialLDLT)
//     and each Transfer is three back-substitutions.
//
// Translation: the objective is blind to translating a connected component
// of the target. One vertex per component is held fixed during the solve,
// then each component C is translated so that its centroid goes where the
// source's motion, extended affinely, takes it:
//   mean_C(result) = s + d + G (t - s),
// with s = mean_C(source_reference), d = mean_C(source_deformed -
// source_reference), t = mean_C(target_reference) (means over C's vertices)
// and G the mean of the Q_j over C's triangles, weighted by target area.
// So for any affine motion x -> L x + b of the whole source (rigid motion,
// uniform scale, ...) the result is exactly L target_reference + b; when
// the source component barely deforms (G ~ I), C follows its centroid
// displacement d.
//
// Degenerate triangles (|e1 x e2| <= degenerate_tolerance * max(|e1|^2,
// |e2|^2), or non-finite): in the target reference they are skipped (no
// term, no 4th vertex); in the source reference they get Q_j = identity
// (treated as undeformed). A degenerate source *deformed* triangle is fine
// (its 4th-vertex offset is 0, the limit of the formula). Vertices in no
// kept target triangle (unreferenced, or only in skipped ones) are moved by
// offset copy: result = target_reference + (source_deformed -
// source_reference). No NaN is produced from finite input.
//
// Units: whatever the meshes use (facetune: millimetres); nothing is scale
// dependent except degenerate_tolerance, which is relative.
// Thread-safety: a DeformationTransfer is immutable after Create; Transfer
// is const and may be called concurrently from several threads.
#ifndef FACETUNE_CORE_EVAL_DEFORMATION_TRANSFER_H_
#define FACETUNE_CORE_EVAL_DEFORMATION_TRANSFER_H_

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

struct DeformationTransferOptions {
  // Weight each triangle's term by its target reference area / mean area
  // instead of 1 (the paper uses 1).
  bool area_weighted = false;
  // Relative threshold for degenerate triangles (dimensionless, see above).
  double degenerate_tolerance = 1e-10;
};

class DeformationTransfer {
 public:
  using Options = DeformationTransferOptions;

  // Builds and factors the system for one target. target_reference needs
  // V >= 1 vertices, finite positions, triangle indices in [0, V) and at
  // least one non-degenerate triangle; InvalidArgument otherwise, Internal
  // if the factorisation fails. The mesh is copied (not retained). Cost on
  // ICT (6,706 vertices, 13,120 triangles, 19,825 unknowns), Release, one
  // core of a shared 2-core machine (deformation_transfer_bench): Create
  // ~26 ms, Transfer ~2.6 ms CPU.
  static absl::StatusOr<DeformationTransfer> Create(
      const Mesh& target_reference, const Options& options = {});

  DeformationTransfer(DeformationTransfer&&) noexcept;
  DeformationTransfer& operator=(DeformationTransfer&&) noexcept;
  ~DeformationTransfer();

  // The target's deformed positions [V, 3] float32 for the source's
  // deformation source_reference -> source_deformed, both [V, 3] float32 with
  // the target's V and vertex order. InvalidArgument if a row count differs
  // from the target's or a position is not finite.
  absl::StatusOr<Positions> Transfer(const Positions& source_reference,
                                     const Positions& source_deformed) const;

  int64_t num_vertices() const { return num_vertices_; }
  // Target triangles that were skipped as degenerate.
  int64_t num_skipped_triangles() const { return num_skipped_; }
  // Connected components of the target over its kept triangles.
  int num_components() const { return num_components_; }
  // Unknowns of the factored system (free vertices + 4th vertices).
  int64_t num_unknowns() const { return num_unknowns_; }

 private:
  struct Solver;         // wraps Eigen::SimplicialLDLT (not movable itself)
  struct ComponentSums;  // per connected component, for the translation

  DeformationTransfer() = default;

  // The right-hand side for one source deformation, [3K, 3]: row 3r + c is
  // column c of sqrt(w_r) Q_r. Adds each kept triangle's area-weighted Q_r
  // and area to its component's sums.
  Eigen::MatrixXd SourceGradients(const Positions& source_reference,
                                  const Positions& source_deformed,
                                  std::vector<ComponentSums>* sums) const;
  // The target's positions from the solution x before the translation
  // step: solved vertices from x, fixed ones at the target reference,
  // unconstrained ones by offset copy. Adds the solved and fixed vertices
  // to their component's sums.
  Eigen::Matrix<double, Eigen::Dynamic, 3> Assemble(
      const Eigen::MatrixXd& x, const Positions& source_reference,
      const Positions& source_deformed, std::vector<ComponentSums>* sums) const;

  int64_t num_vertices_ = 0;
  int64_t num_skipped_ = 0;
  int num_components_ = 0;
  int64_t num_unknowns_ = 0;
  Options options_;
  // Kept (non-degenerate) target triangles, [K, 3].
  Triangles kept_triangles_;
  // Target reference area per kept triangle.
  std::vector<double> kept_areas_;
  // sqrt(w_j) per kept triangle.
  Eigen::VectorXd row_weights_;
  // A^T restricted to the free unknowns, [num_unknowns, 3K].
  Eigen::SparseMatrix<double> a_transpose_;
  // Contribution of the fixed vertices to A x, [3K, 3] (x, y, z).
  Eigen::MatrixXd fixed_rhs_;
  // Per vertex: its column among the unknowns, or kFixed / kUnconstrained.
  std::vector<int32_t> vertex_column_;
  // Per vertex: its component in [0, num_components_), or -1.
  std::vector<int32_t> vertex_component_;
  // Target reference positions, [V, 3] double.
  Eigen::Matrix<double, Eigen::Dynamic, 3> target_;
  std::unique_ptr<Solver> solver_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_EVAL_DEFORMATION_TRANSFER_H_
