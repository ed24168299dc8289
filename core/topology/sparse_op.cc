#include "core/topology/sparse_op.h"

#include <cassert>
#include <cmath>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace facetune {

bool SparseOpsEqual(const SparseOp& a, const SparseOp& b) {
  if (a.out != b.out || a.in != b.in || a.rows != b.rows || a.cols != b.cols ||
      a.values.size() != b.values.size()) {
    return false;
  }
  return a.values.empty() || std::memcmp(a.values.data(), b.values.data(),
                                         a.values.size() * sizeof(float)) == 0;
}

absl::Status ValidateSparseOp(const SparseOp& op) {
  if (op.out < 0 || op.in < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("negative operator shape (", op.out, ", ", op.in, ")"));
  }
  if (op.rows.size() != op.values.size() ||
      op.cols.size() != op.values.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("operator arrays differ in length: rows ", op.rows.size(),
                     ", cols ", op.cols.size(), ", values ", op.values.size()));
  }
  for (size_t k = 0; k < op.values.size(); ++k) {
    if (op.rows[k] < 0 || op.rows[k] >= op.out || op.cols[k] < 0 ||
        op.cols[k] >= op.in) {
      return absl::InvalidArgumentError(absl::StrCat(
          "operator entry ", k, " at (", op.rows[k], ", ", op.cols[k],
          ") is outside the shape (", op.out, ", ", op.in, ")"));
    }
    if (!std::isfinite(op.values[k])) {
      return absl::InvalidArgumentError(
          absl::StrCat("operator entry ", k, " is not finite"));
    }
    if (k > 0 &&
        (op.rows[k] < op.rows[k - 1] ||
         (op.rows[k] == op.rows[k - 1] && op.cols[k] <= op.cols[k - 1]))) {
      return absl::InvalidArgumentError(
          absl::StrCat("operator entry ", k, " is not sorted after entry ",
                       k - 1, " or repeats it"));
    }
  }
  return absl::OkStatus();
}

Positions ApplySparseOp(const SparseOp& op, const Positions& x) {
  assert(x.rows() == op.in);
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> acc =
      Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>::Zero(op.out,
                                                                      3);
  for (size_t k = 0; k < op.values.size(); ++k) {
    acc.row(op.rows[k]) +=
        static_cast<double>(op.values[k]) * x.row(op.cols[k]).cast<double>();
  }
  return acc.cast<float>();
}

}  // namespace facetune
