#include "core/nn/layers.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/init.h>

#include <cmath>

namespace facetune {

SpiralConvImpl::SpiralConvImpl(SpiralConvOptions options)
    : options_(std::move(options)) {
  TORCH_CHECK(options_.spiral != nullptr, "SpiralConv needs a spiral operator");
  TORCH_CHECK(options_.spiral->out == options_.spiral->in * options_.length,
              "SpiralConv: operator rows != vertices * length");
  linear_ = register_module(
      "linear", torch::nn::Linear(options_.in_channels * options_.length,
                                  options_.out_channels));
  reset_parameters();
}

void SpiralConvImpl::reset_parameters() {
  torch::NoGradGuard no_grad;
  torch::nn::init::kaiming_uniform_(linear_->weight, /*a=*/1.0);
  torch::nn::init::zeros_(linear_->bias);
}

bool SpiralConvImpl::multiplies_first() const {
  return options_.spiral_sum != nullptr &&
         options_.in_channels >= options_.out_channels;
}

torch::Tensor SpiralConvImpl::forward(const torch::Tensor& x) {
  if (multiplies_first()) return MultiplyFirst(x, *options_.spiral_sum);
  return GatherFirst(x, *options_.spiral);
}

torch::Tensor SpiralConvImpl::GatherFirst(const torch::Tensor& x,
                                          const CsrOperator& gather) {
  const int64_t b = x.size(0);
  const int64_t l = options_.length, cin = options_.in_channels;
  const torch::Tensor g = CsrApply(x, gather);  // [B, R*L, in]
  return linear_(g.view({b, gather.out / l, l * cin}));
}

torch::Tensor SpiralConvImpl::MultiplyFirst(const torch::Tensor& x,
                                            const CsrOperator& sum) {
  const int64_t b = x.size(0), u = x.size(1);
  const int64_t l = options_.length, cin = options_.in_channels,
                cout = options_.out_channels;
  // weight [out, L*in] -> per-position blocks W_k [out, in] stacked as
  // [L*out, in]; z[b, u, k*out + o] = (x[b, u] W_k^T)[o].
  const torch::Tensor w =
      linear_->weight.view({cout, l, cin}).transpose(0, 1).reshape({l * cout, cin});
  const torch::Tensor z = torch::matmul(x, w.t());  // [B, U, L*out]
  return CsrApply(z.view({b, u * l, cout}), sum) + linear_->bias;
}

torch::Tensor InstanceNormVertices(const torch::Tensor& x, double eps) {
  const torch::Tensor mean = x.mean(1, /*keepdim=*/true);
  const torch::Tensor var = (x - mean).pow(2).mean(1, /*keepdim=*/true);
  return (x - mean) * torch::rsqrt(var + eps);
}

torch::Tensor AdaIn(const torch::Tensor& x, const torch::Tensor& mu,
                    const torch::Tensor& sigma) {
  return InstanceNormVertices(x) * sigma.unsqueeze(1) + mu.unsqueeze(1);
}

SpiralBlockImpl::SpiralBlockImpl(SpiralBlockOptions options)
    : options_(std::move(options)) {
  conv_ = register_module("conv", SpiralConv(options_.conv));
  if (!options_.fuse) return;
  const SpiralConvOptions& c = options_.conv;
  const bool select = options_.down && options_.norm == Norm::kNone &&
                      IsRowSelection(*options_.down);
  if (options_.up) {
    TORCH_CHECK(options_.up->out == c.spiral->in,
                "SpiralBlock: up-sampling does not reach the conv's level");
    const auto sum =
        c.spiral_sum ? c.spiral_sum : SpiralSumFromGather(*c.spiral, c.length);
    up_sum_ = MultiplyCsr(*sum, *KronIdentityCsr(*options_.up, c.length));
    if (select) up_sum_ = MultiplyCsr(*options_.down, *up_sum_);
  } else if (select) {
    down_gather_ =
        MultiplyCsr(*KronIdentityCsr(*options_.down, c.length), *c.spiral);
  }
  down_folded_ = select;
}

torch::Tensor SpiralBlockImpl::forward(const torch::Tensor& input,
                                       const torch::Tensor& mu,
                                       const torch::Tensor& sigma) {
  torch::Tensor x;
  if (up_sum_) {
    x = conv_->MultiplyFirst(input, *up_sum_);
  } else if (down_gather_) {
    x = conv_->GatherFirst(input, *down_gather_);
  } else {
    x = conv_(options_.up ? CsrApply(input, *options_.up) : input);
  }
  switch (options_.norm) {
    case Norm::kInstance:
      x = InstanceNormVertices(x);
      break;
    case Norm::kAdaIn:
      x = AdaIn(x, mu, sigma);
      break;
    case Norm::kNone:
      break;
  }
  x = torch::nn::functional::elu(x);
  return options_.down && !down_folded_ ? CsrApply(x, *options_.down) : x;
}

SpiralResBlockImpl::SpiralResBlockImpl(int64_t channels,
                                       std::shared_ptr<const CsrOperator> spiral,
                                       int64_t length, Norm norm) {
  SpiralBlockOptions o(SpiralConvOptions(channels, channels, spiral, length));
  o.norm = norm;
  a_ = register_module("a", SpiralBlock(o));
  b_ = register_module("b", SpiralBlock(o));
}

torch::Tensor SpiralResBlockImpl::forward(const torch::Tensor& x,
                                          const torch::Tensor& mu_a,
                                          const torch::Tensor& sigma_a,
                                          const torch::Tensor& mu_b,
                                          const torch::Tensor& sigma_b) {
  return x + b_(a_(x, mu_a, sigma_a), mu_b, sigma_b);
}

}  // namespace facetune
