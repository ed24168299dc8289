#include "core/nn/csr_op.h"

#include <ATen/Parallel.h>
#include <ATen/core/grad_mode.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <numeric>
#include <vector>

#include "absl/strings/str_cat.h"

namespace facetune {
namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// 16 floats, unaligned; GCC lowers it to the clone's widest vectors (one
// zmm, two ymm or four xmm).
typedef float Vec16 __attribute__((vector_size(64), aligned(4), may_alias));

// Rows [begin, end) of the flattened [B * out_rows] output. kC: the channel
// count when known at compile time (0: ch at run time); kC a multiple of 16
// accumulates in vector registers.
template <int64_t kC>
inline __attribute__((always_inline)) void CsrRowsT(
    int64_t begin, int64_t end, int64_t out_rows, int64_t in_rows,
    int64_t ch_runtime, const float* xp, float* yp, const int64_t* rp,
    const int64_t* cp, const float* vp, bool unit) {
  const int64_t ch = kC != 0 ? kC : ch_runtime;
  int64_t b = begin / out_rows, r = begin % out_rows;
  const float* base = xp + b * in_rows * ch;
  for (int64_t i = begin; i < end; ++i, ++r) {
    if (r == out_rows) {
      r = 0;
      base += in_rows * ch;
    }
    float* __restrict__ dst = yp + i * ch;
    const int64_t j0 = rp[r], j1 = rp[r + 1];
    if constexpr (kC != 0 && kC % 16 == 0) {
      constexpr int64_t kV = kC / 16;
      Vec16 acc[kV] = {};
      if (unit) {
        for (int64_t j = j0; j < j1; ++j) {
          const Vec16* s = reinterpret_cast<const Vec16*>(base + cp[j] * kC);
          for (int64_t q = 0; q < kV; ++q) acc[q] += s[q];
        }
      } else {
        for (int64_t j = j0; j < j1; ++j) {
          const float w = vp[j];
          const Vec16* s = reinterpret_cast<const Vec16*>(base + cp[j] * kC);
          for (int64_t q = 0; q < kV; ++q) acc[q] += w * s[q];
        }
      }
      Vec16* d = reinterpret_cast<Vec16*>(dst);
      for (int64_t q = 0; q < kV; ++q) d[q] = acc[q];
      continue;
    }
    if (j0 == j1) {
      for (int64_t c = 0; c < ch; ++c) dst[c] = 0.0f;
      continue;
    }
    if (unit) {
      const float* __restrict__ src = base + cp[j0] * ch;
      for (int64_t c = 0; c < ch; ++c) dst[c] = src[c];
      for (int64_t j = j0 + 1; j < j1; ++j) {
        const float* __restrict__ s = base + cp[j] * ch;
        for (int64_t c = 0; c < ch; ++c) dst[c] += s[c];
      }
    } else {
      const float w0 = vp[j0];
      const float* __restrict__ src = base + cp[j0] * ch;
      for (int64_t c = 0; c < ch; ++c) dst[c] = w0 * src[c];
      for (int64_t j = j0 + 1; j < j1; ++j) {
        const float w = vp[j];
        const float* __restrict__ s = base + cp[j] * ch;
        for (int64_t c = 0; c < ch; ++c) dst[c] += w * s[c];
      }
    }
  }
}

// Compiled for AVX-512 and AVX2 as well as the baseline, chosen at load
// time by CPU features (the build targets plain x86-64). Clones may round
// differently where the compiler contracts to FMA.
__attribute__((target_clones("avx512f", "avx2", "default"))) void CsrRows(
    int64_t begin, int64_t end, int64_t out_rows, int64_t in_rows, int64_t ch,
    const float* xp, float* yp, const int64_t* rp, const int64_t* cp,
    const float* vp, bool unit) {
  switch (ch) {
    case 3:
      return CsrRowsT<3>(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp,
                         unit);
    case 16:
      return CsrRowsT<16>(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp,
                          unit);
    case 32:
      return CsrRowsT<32>(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp,
                          unit);
    case 64:
      return CsrRowsT<64>(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp,
                          unit);
    default:
      return CsrRowsT<0>(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp,
                         unit);
  }
}

// y[b, r, :] = sum_j val[j] * x[b, col[j], :] over CSR rows, no autograd.
at::Tensor CsrKernel(const at::Tensor& x, int64_t out_rows,
                     const at::Tensor& row_ptr, const at::Tensor& col,
                     const at::Tensor& val, bool unit) {
  const at::Tensor xc = x.contiguous();
  const int64_t batch = xc.size(0), in_rows = xc.size(1), ch = xc.size(2);
  at::Tensor y = at::empty({batch, out_rows, ch}, xc.options());
  const float* xp = xc.data_ptr<float>();
  float* yp = y.data_ptr<float>();
  const int64_t* rp = row_ptr.data_ptr<int64_t>();
  const int64_t* cp = col.data_ptr<int64_t>();
  const float* vp = val.data_ptr<float>();
  const int64_t total = batch * out_rows;
  // Grain: keep tasks >= ~16k floats.
  const int64_t grain = std::max<int64_t>(1, 16384 / std::max<int64_t>(ch, 1));
  if (total <= grain || at::get_num_threads() == 1) {
    CsrRows(0, total, out_rows, in_rows, ch, xp, yp, rp, cp, vp, unit);
  } else {
    at::parallel_for(0, total, grain, [&](int64_t begin, int64_t end) {
      CsrRows(begin, end, out_rows, in_rows, ch, xp, yp, rp, cp, vp, unit);
    });
  }
  return y;
}

struct CsrApplyFunction : public torch::autograd::Function<CsrApplyFunction> {
  // Tensors: forward operator (rp, col, val) and its transpose (trp, tcol,
  // tval); sizes: out rows of the forward, in rows (= out of the transpose).
  static at::Tensor forward(AutogradContext* ctx, const at::Tensor& x,
                            const at::Tensor& rp, const at::Tensor& col,
                            const at::Tensor& val, const at::Tensor& trp,
                            const at::Tensor& tcol, const at::Tensor& tval,
                            int64_t out_rows, int64_t in_rows, bool unit) {
    ctx->save_for_backward({rp, col, val, trp, tcol, tval});
    ctx->saved_data["out_rows"] = out_rows;
    ctx->saved_data["in_rows"] = in_rows;
    ctx->saved_data["unit"] = unit;
    return CsrKernel(x, out_rows, rp, col, val, unit);
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const int64_t out_rows = ctx->saved_data["out_rows"].toInt();
    const int64_t in_rows = ctx->saved_data["in_rows"].toInt();
    const bool unit = ctx->saved_data["unit"].toBool();
    // d/dx of A x is A^T g: the same function on the transposed operator,
    // so this is differentiable again.
    at::Tensor gx =
        CsrApplyFunction::apply(grad[0], saved[3], saved[4], saved[5], saved[0],
                                saved[1], saved[2], in_rows, out_rows, unit);
    (void)out_rows;
    return {gx,           at::Tensor(), at::Tensor(), at::Tensor(),
            at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor(),
            at::Tensor(), at::Tensor()};
  }
};

// CSR (row_ptr, col, val) of the COO triplets sorted by (row, col).
void ToCsr(int64_t rows, const std::vector<int64_t>& r,
           const std::vector<int64_t>& c, const std::vector<float>& v,
           at::Tensor* row_ptr, at::Tensor* col, at::Tensor* val) {
  std::vector<int64_t> order(r.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return r[a] != r[b] ? r[a] < r[b] : c[a] < c[b];
  });
  *row_ptr = at::zeros({rows + 1}, at::kLong);
  *col = at::empty({static_cast<int64_t>(r.size())}, at::kLong);
  *val = at::empty({static_cast<int64_t>(r.size())}, at::kFloat);
  int64_t* rp = row_ptr->data_ptr<int64_t>();
  int64_t* cp = col->data_ptr<int64_t>();
  float* vp = val->data_ptr<float>();
  for (size_t k = 0; k < order.size(); ++k) {
    rp[r[order[k]] + 1] += 1;
    cp[k] = c[order[k]];
    vp[k] = v[order[k]];
  }
  for (int64_t i = 0; i < rows; ++i) rp[i + 1] += rp[i];
}

std::shared_ptr<const CsrOperator> Build(int64_t out, int64_t in,
                                         const std::vector<int64_t>& r,
                                         const std::vector<int64_t>& c,
                                         const std::vector<float>& v) {
  auto op = std::make_shared<CsrOperator>();
  op->out = out;
  op->in = in;
  ToCsr(out, r, c, v, &op->row_ptr, &op->col, &op->val);
  ToCsr(in, c, r, v, &op->t_row_ptr, &op->t_col, &op->t_val);
  op->unit = std::all_of(v.begin(), v.end(), [](float w) { return w == 1.0f; });
  return op;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const CsrOperator>> MakeCsr(const SparseOp& op) {
  if (absl::Status s = ValidateSparseOp(op); !s.ok()) return s;
  return Build(op.out, op.in, op.rows, op.cols, op.values);
}

std::shared_ptr<const CsrOperator> MakeSpiralCsr(const Spirals& spirals) {
  const int64_t v = spirals.num_vertices(), l = spirals.length;
  std::vector<int64_t> r(static_cast<size_t>(v * l)), c(r.size());
  for (int64_t i = 0; i < v; ++i) {
    for (int64_t k = 0; k < l; ++k) {
      r[i * l + k] = i * l + k;
      c[i * l + k] = spirals.indices(i, k);
    }
  }
  return Build(v * l, v, r, c, std::vector<float>(r.size(), 1.0f));
}

std::shared_ptr<const CsrOperator> MakeSpiralSumCsr(const Spirals& spirals) {
  const int64_t v = spirals.num_vertices(), l = spirals.length;
  std::vector<int64_t> r(static_cast<size_t>(v * l)), c(r.size());
  for (int64_t i = 0; i < v; ++i) {
    for (int64_t k = 0; k < l; ++k) {
      r[i * l + k] = i;
      c[i * l + k] = static_cast<int64_t>(spirals.indices(i, k)) * l + k;
    }
  }
  return Build(v, v * l, r, c, std::vector<float>(r.size(), 1.0f));
}

std::shared_ptr<const CsrOperator> MultiplyCsr(const CsrOperator& a,
                                               const CsrOperator& b) {
  TORCH_CHECK(a.in == b.out, "MultiplyCsr: ", a.out, "x", a.in, " times ",
              b.out, "x", b.in);
  const int64_t* arp = a.row_ptr.data_ptr<int64_t>();
  const int64_t* acp = a.col.data_ptr<int64_t>();
  const float* avp = a.val.data_ptr<float>();
  const int64_t* brp = b.row_ptr.data_ptr<int64_t>();
  const int64_t* bcp = b.col.data_ptr<int64_t>();
  const float* bvp = b.val.data_ptr<float>();
  std::vector<int64_t> r, c;
  std::vector<float> v;
  // Dense accumulator per output row, over b's columns.
  std::vector<float> acc(static_cast<size_t>(b.in), 0.0f);
  std::vector<int64_t> where(static_cast<size_t>(b.in), -1);
  std::vector<int64_t> touched;
  for (int64_t i = 0; i < a.out; ++i) {
    touched.clear();
    for (int64_t p = arp[i]; p < arp[i + 1]; ++p) {
      const int64_t m = acp[p];
      for (int64_t q = brp[m]; q < brp[m + 1]; ++q) {
        const int64_t j = bcp[q];
        if (where[j] != i) {
          where[j] = i;
          acc[j] = 0.0f;
          touched.push_back(j);
        }
        acc[j] += avp[p] * bvp[q];
      }
    }
    for (int64_t j : touched) {
      r.push_back(i);
      c.push_back(j);
      v.push_back(acc[j]);
    }
  }
  return Build(a.out, b.in, r, c, v);
}

std::shared_ptr<const CsrOperator> KronIdentityCsr(const CsrOperator& a,
                                                   int64_t l) {
  const int64_t* rp = a.row_ptr.data_ptr<int64_t>();
  const int64_t* cp = a.col.data_ptr<int64_t>();
  const float* vp = a.val.data_ptr<float>();
  std::vector<int64_t> r, c;
  std::vector<float> v;
  for (int64_t i = 0; i < a.out; ++i) {
    for (int64_t k = 0; k < l; ++k) {
      for (int64_t p = rp[i]; p < rp[i + 1]; ++p) {
        r.push_back(i * l + k);
        c.push_back(cp[p] * l + k);
        v.push_back(vp[p]);
      }
    }
  }
  return Build(a.out * l, a.in * l, r, c, v);
}

std::shared_ptr<const CsrOperator> SpiralSumFromGather(
    const CsrOperator& spiral, int64_t l) {
  TORCH_CHECK(l > 0 && spiral.out == spiral.in * l && IsRowSelection(spiral),
              "SpiralSumFromGather: not a spiral gather of length ", l);
  const int64_t v = spiral.in;
  const int64_t* cp = spiral.col.data_ptr<int64_t>();
  std::vector<int64_t> r(static_cast<size_t>(v * l)), c(r.size());
  for (int64_t i = 0; i < v; ++i) {
    for (int64_t k = 0; k < l; ++k) {
      r[i * l + k] = i;
      c[i * l + k] = cp[i * l + k] * l + k;
    }
  }
  return Build(v, v * l, r, c, std::vector<float>(r.size(), 1.0f));
}

bool IsRowSelection(const CsrOperator& op) {
  if (!op.unit) return false;
  const int64_t* rp = op.row_ptr.data_ptr<int64_t>();
  for (int64_t i = 0; i < op.out; ++i) {
    if (rp[i + 1] - rp[i] != 1) return false;
  }
  return true;
}

at::Tensor CsrApply(const at::Tensor& x, const CsrOperator& op) {
  TORCH_CHECK(
      x.dim() == 3 && x.size(1) == op.in && x.scalar_type() == at::kFloat,
      "CsrApply: expected [B, ", op.in, ", C] float32, got ", x.sizes());
  if (!at::GradMode::is_enabled() || !x.requires_grad()) {
    // No graph to record (InferenceMode, no_grad, constants): skip the
    // autograd node.
    return CsrKernel(x, op.out, op.row_ptr, op.col, op.val, op.unit);
  }
  return CsrApplyFunction::apply(x, op.row_ptr, op.col, op.val, op.t_row_ptr,
                                 op.t_col, op.t_val, op.out, op.in, op.unit);
}

at::Tensor CsrApplyReference(const at::Tensor& x, const CsrOperator& op) {
  // Expand CSR rows back to COO.
  const at::Tensor counts = op.row_ptr.slice(0, 1) - op.row_ptr.slice(0, 0, -1);
  const at::Tensor rows =
      at::repeat_interleave(at::arange(op.out, at::kLong), counts);
  at::Tensor g = x.index_select(1, op.col) * op.val.view({1, -1, 1});
  return at::zeros({x.size(0), op.out, x.size(2)}, x.options())
      .index_add(1, rows, g);
}

}  // namespace facetune
