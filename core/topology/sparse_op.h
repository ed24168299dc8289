// A sparse linear operator in COO form, laid out so that libtorch can wrap it
// without conversion: torch::sparse_coo_tensor(stack({rows, cols}), values,
// {out, in}).
//
// Thread-safety: a value type; concurrent reads are safe.
#ifndef FACETUNE_CORE_TOPOLOGY_SPARSE_OP_H_
#define FACETUNE_CORE_TOPOLOGY_SPARSE_OP_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "core/mesh/mesh.h"

namespace facetune {

// y = A x with A of shape (out, in). Entries are sorted by (row, col), with
// no duplicate (row, col) pair.
struct SparseOp {
  int64_t out = 0;            // number of rows of A
  int64_t in = 0;             // number of columns of A
  std::vector<int64_t> rows;  // [nnz] int64, each in [0, out)
  std::vector<int64_t> cols;  // [nnz] int64, each in [0, in)
  std::vector<float> values;  // [nnz] float32

  int64_t nnz() const { return static_cast<int64_t>(values.size()); }
};

// Exact equality (shape, indices, bitwise values).
bool SparseOpsEqual(const SparseOp& a, const SparseOp& b);

// OkStatus, or InvalidArgument naming the first problem: array lengths that
// differ, an index out of range, entries not sorted by (row, col) or
// repeated, a non-finite value.
absl::Status ValidateSparseOp(const SparseOp& op);

// Applies the operator to per-vertex positions: x is [in, 3], the result is
// [out, 3], accumulated in double and rounded to float32. Requires
// x.rows() == op.in (checked by the caller; asserts otherwise).
Positions ApplySparseOp(const SparseOp& op, const Positions& x);

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_SPARSE_OP_H_
