// Fixed sparse linear operators on batched vertex features, the two gathers
// of FaceTuneGAN: the spiral gather (SpiralNet++) and the CoMA pooling
// (down-sampling selection, barycentric up-sampling).
//
// y[b, r, :] = sum_{j in row r} w_j x[b, col_j, :]
//
// PyTorch computes such gathers with index_select and, in the backward pass,
// index_add/index_put with accumulate, which serialises on atomics and was 43%
// of a training step in the PyTorch peer. Here the backward is the same
// kernel over the transposed operator, precomputed once (a gather again, no
// scatter), and it is itself differentiable, so double backward (the R1
// penalty) works.
//
// Thread-safety: a CsrOperator is immutable after MakeCsr*; CsrApply is
// reentrant and parallel over rows (at::parallel_for).
#ifndef FACETUNE_CORE_NN_CSR_OP_H_
#define FACETUNE_CORE_NN_CSR_OP_H_

#include <ATen/ATen.h>

#include <memory>

#include "absl/status/statusor.h"
#include "core/topology/sparse_op.h"
#include "core/topology/spiral.h"

namespace facetune {

struct CsrOperator {
  int64_t out = 0;               // rows of A
  int64_t in = 0;                // columns of A
  at::Tensor row_ptr, col, val;  // A:   [out+1] int64, [nnz] int64, [nnz] f32
  at::Tensor t_row_ptr, t_col,
      t_val;  // A^T: [in+1]  int64, [nnz] int64, [nnz] f32
  // True when every value is 1 (spirals, down-sampling): no multiply.
  bool unit = false;
};

// From a COO operator (core/topology): InvalidArgument if malformed.
absl::StatusOr<std::shared_ptr<const CsrOperator>> MakeCsr(const SparseOp& op);

// The spiral gather as an operator from V vertices to V * L rows: row
// v * L + k selects vertex spirals.indices(v, k).
std::shared_ptr<const CsrOperator> MakeSpiralCsr(const Spirals& spirals);

// The transpose-like "spiral sum" for convolving after the linear map: from
// V * L rows (row u * L + k holds vertex u's features as seen from spiral
// position k) to V rows, row v summing rows spirals(v, k) * L + k over k.
std::shared_ptr<const CsrOperator> MakeSpiralSumCsr(const Spirals& spirals);

// The product A B as an operator ([a.out, b.in]; requires a.in == b.out),
// duplicates summed. Precomputed once, at construction of a layer.
std::shared_ptr<const CsrOperator> MultiplyCsr(const CsrOperator& a,
                                               const CsrOperator& b);

// A (x) I_L: row r * L + k holds A[r, c] at column c * L + k ([a.out * L,
// a.in * L]), i.e. A applied to each of L interleaved channel groups.
std::shared_ptr<const CsrOperator> KronIdentityCsr(const CsrOperator& a,
                                                   int64_t l);

// The spiral sum of MakeSpiralSumCsr from the spiral gather of
// MakeSpiralCsr (whose rows v * L + k hold exactly one column each).
std::shared_ptr<const CsrOperator> SpiralSumFromGather(
    const CsrOperator& spiral, int64_t l);

// True when every row holds exactly one entry of value 1 (a row selection,
// as CoMA's down-sampling).
bool IsRowSelection(const CsrOperator& op);

// x [B, in, C] float32 -> [B, out, C] float32; differentiable in x (any
// order). A non-contiguous x is copied first.
at::Tensor CsrApply(const at::Tensor& x, const CsrOperator& op);

// The same through index_select + index_add (PyTorch's way), for tests and
// the benchmark baseline.
at::Tensor CsrApplyReference(const at::Tensor& x, const CsrOperator& op);

}  // namespace facetune

#endif  // FACETUNE_CORE_NN_CSR_OP_H_
