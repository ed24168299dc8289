// FaceTuneGAN's building blocks as libtorch modules (XImpl + TORCH_MODULE(X)
// + XOptions). Features are [B, V, C] float32: batch, vertices, channels.
// forward() does tensor math only; construction validates.
#ifndef FACETUNE_CORE_NN_LAYERS_H_
#define FACETUNE_CORE_NN_LAYERS_H_

#include <torch/nn/module.h>
#include <torch/nn/modules/container/any.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <memory>

#include "core/nn/csr_op.h"

namespace facetune {

// SpiralNet++ convolution: gather each vertex's spiral (length L) and apply
// one linear layer to the concatenated L * in_channels features.
struct SpiralConvOptions {
  SpiralConvOptions(int64_t in, int64_t out,
                    std::shared_ptr<const CsrOperator> spiral, int64_t length)
      : in_channels(in),
        out_channels(out),
        spiral(std::move(spiral)),
        length(length) {}
  int64_t in_channels;
  int64_t out_channels;
  std::shared_ptr<const CsrOperator> spiral;  // MakeSpiralCsr of the level
  int64_t length;                             // spiral length L
  // MakeSpiralSumCsr of the level. When set and in_channels > out_channels,
  // forward multiplies first (x W_k for every k, [V, L * out]) and sums over
  // the spiral after: the same result with L * out instead of L * in values
  // materialised and a GEMM with a small K (see docs/nn.md).
  std::shared_ptr<const CsrOperator> spiral_sum;
};

class SpiralConvImpl : public torch::nn::Module {
 public:
  explicit SpiralConvImpl(SpiralConvOptions options);
  // [B, V, in] -> [B, V, out]
  torch::Tensor forward(const torch::Tensor& x);
  bool multiplies_first() const;

  // The two evaluation orders over another operator than the level's own,
  // for blocks that fold their sampling into the convolution (the weights
  // are the same):
  // gather first: `gather` has R * L rows (row r * L + k: what spiral
  // position k of output row r sees) over x's rows; [B, gather.in, in] ->
  // [B, R, out].
  torch::Tensor GatherFirst(const torch::Tensor& x, const CsrOperator& gather);
  // multiply first: z[b, u, k * out + o] = (x[b, u] W_k^T)[o], then `sum`
  // ([R, U * L] over z's rows u * L + k) and the bias; [B, U, in] ->
  // [B, R, out].
  torch::Tensor MultiplyFirst(const torch::Tensor& x, const CsrOperator& sum);
  const SpiralConvOptions& options() const { return options_; }
  void reset_parameters();  // Kaiming-uniform (a = 1), zero bias

 private:
  SpiralConvOptions options_;
  torch::nn::Linear linear_{nullptr};
};
TORCH_MODULE(SpiralConv);

// A fixed sampling operator (down: selection; up: barycentric weights).
class PoolImpl : public torch::nn::Module {
 public:
  explicit PoolImpl(std::shared_ptr<const CsrOperator> op)
      : op_(std::move(op)) {}
  // [B, op.in, C] -> [B, op.out, C]
  torch::Tensor forward(const torch::Tensor& x) { return CsrApply(x, *op_); }

 private:
  std::shared_ptr<const CsrOperator> op_;
};
TORCH_MODULE(Pool);

enum class Norm { kNone, kInstance, kAdaIn };

// Instance normalization over vertices, per sample and channel, without
// affine parameters: (x - mean_v) / sqrt(var_v + eps).
torch::Tensor InstanceNormVertices(const torch::Tensor& x, double eps = 1e-5);
// AdaIN: sigma * InstanceNorm(x) + mu with mu, sigma [B, C].
torch::Tensor AdaIn(const torch::Tensor& x, const torch::Tensor& mu,
                    const torch::Tensor& sigma);

// ELU(AdaIn(x, mu, sigma)), or ELU(InstanceNormVertices(x)) when mu and
// sigma are undefined, in one pass for the statistics and one for the
// output (backward: two passes, from x and the output), instead of ~10
// ATen ops each way. x [B, V, C] float32, mu, sigma [B, C] float32;
// returns [B, V, C]. Differentiable in x, mu and sigma, twice too (double
// backward through the composite formula).
torch::Tensor NormElu(const torch::Tensor& x, const torch::Tensor& mu = {},
                      const torch::Tensor& sigma = {}, double eps = 1e-5);

// [up-sample] -> spiral conv -> norm -> ELU -> [down-sample].
struct SpiralBlockOptions {
  SpiralBlockOptions(SpiralConvOptions conv) : conv(std::move(conv)) {}
  SpiralConvOptions conv;
  Norm norm = Norm::kNone;
  std::shared_ptr<const CsrOperator> up;    // applied before the conv
  std::shared_ptr<const CsrOperator> down;  // applied after the activation
  // Fold the sampling into the convolution (the same function, fewer
  // operations; see docs/nn.md): with `up`, multiply at the coarse level
  // and apply spiral_sum * (up (x) I_L) (4x fewer GEMM rows on CoMA levels);
  // with a selecting `down` and Norm::kNone (nothing mixes vertices between
  // the conv and the selection), compute only the selected rows. Off: the
  // literal order, for tests.
  bool fuse = true;
};

class SpiralBlockImpl : public torch::nn::Module {
 public:
  explicit SpiralBlockImpl(SpiralBlockOptions options);
  // mu, sigma [B, out] are used (and required) only with Norm::kAdaIn.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mu = {},
                        const torch::Tensor& sigma = {});
  int64_t out_channels() const { return options_.conv.out_channels; }

 private:
  SpiralBlockOptions options_;
  SpiralConv conv_{nullptr};
  // Precomputed fused operators (not module buffers: parameters and
  // serialized state are the unfused block's).
  // [R, V_coarse * L]: (down?) * spiral_sum * (up (x) I_L), with `up`.
  std::shared_ptr<const CsrOperator> up_sum_;
  // [V_coarse * L, V]: (down (x) I_L) * spiral, with a selecting down only.
  std::shared_ptr<const CsrOperator> down_gather_;
  bool down_folded_ = false;  // the selection is in up_sum_ or down_gather_
};
TORCH_MODULE(SpiralBlock);

// x + block_b(block_a(x)), both blocks C -> C on one level.
class SpiralResBlockImpl : public torch::nn::Module {
 public:
  SpiralResBlockImpl(int64_t channels,
                     std::shared_ptr<const CsrOperator> spiral, int64_t length,
                     Norm norm);
  // With Norm::kAdaIn: (mu_a, sigma_a) for the first block, (mu_b, sigma_b)
  // for the second.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& mu_a = {},
                        const torch::Tensor& sigma_a = {},
                        const torch::Tensor& mu_b = {},
                        const torch::Tensor& sigma_b = {});

 private:
  SpiralBlock a_{nullptr}, b_{nullptr};
};
TORCH_MODULE(SpiralResBlock);

}  // namespace facetune

#endif  // FACETUNE_CORE_NN_LAYERS_H_
