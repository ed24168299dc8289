#include "core/nn/layers.h"

#include <torch/csrc/autograd/autograd.h>
#include <torch/csrc/autograd/custom_function.h>
#include <torch/nn/functional/activation.h>
#include <torch/nn/init.h>

#include <algorithm>
#include <cmath>
#include <vector>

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
  const torch::Tensor w = linear_->weight.view({cout, l, cin})
                              .transpose(0, 1)
                              .reshape({l * cout, cin});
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

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// Per-(sample, channel) statistics and the fused ELU(sigma * n + mu) over
// x [B, V, C] contiguous; mean, rstd [B, C]. Sums run in float over
// blocks of kBlock vertices and in double across blocks.
constexpr int64_t kBlock = 256;

// Writes the affine part sigma * n + mu to y (ELU follows, vectorized, in
// place).
__attribute__((target_clones("avx512f", "avx2", "default"))) void
NormAffineKernel(const float* __restrict__ x, int64_t batch, int64_t v,
                 int64_t c, const float* mu, const float* sigma, double eps,
                 float* __restrict__ y, float* mean, float* rstd) {
  std::vector<double> sum(c), sq(c);
  std::vector<float> part_v(c);
  float* __restrict__ part = part_v.data();
  for (int64_t b = 0; b < batch; ++b) {
    const float* xb = x + b * v * c;
    std::fill(sum.begin(), sum.end(), 0.0);
    for (int64_t v0 = 0; v0 < v; v0 += kBlock) {
      std::fill(part, part + c, 0.0f);
      const int64_t v1 = std::min(v, v0 + kBlock);
      for (int64_t i = v0; i < v1; ++i) {
        const float* __restrict__ row = xb + i * c;
        for (int64_t k = 0; k < c; ++k) part[k] += row[k];
      }
      for (int64_t k = 0; k < c; ++k) sum[k] += part[k];
    }
    std::vector<float> m_v(c);
    float* __restrict__ m = m_v.data();
    for (int64_t k = 0; k < c; ++k) m[k] = static_cast<float>(sum[k] / v);
    std::fill(sq.begin(), sq.end(), 0.0);
    for (int64_t v0 = 0; v0 < v; v0 += kBlock) {
      std::fill(part, part + c, 0.0f);
      const int64_t v1 = std::min(v, v0 + kBlock);
      for (int64_t i = v0; i < v1; ++i) {
        const float* __restrict__ row = xb + i * c;
        for (int64_t k = 0; k < c; ++k) {
          const float d = row[k] - m[k];
          part[k] += d * d;
        }
      }
      for (int64_t k = 0; k < c; ++k) sq[k] += part[k];
    }
    // a = scale * x + shift with scale = sigma * r, shift = mu - scale m.
    std::vector<float> scale_v(c), shift_v(c);
    float* __restrict__ scale = scale_v.data();
    float* __restrict__ shift = shift_v.data();
    for (int64_t k = 0; k < c; ++k) {
      const float r = static_cast<float>(1.0 / std::sqrt(sq[k] / v + eps));
      mean[b * c + k] = m[k];
      rstd[b * c + k] = r;
      const float g = sigma ? sigma[b * c + k] : 1.0f;
      scale[k] = g * r;
      shift[k] = (mu ? mu[b * c + k] : 0.0f) - scale[k] * m[k];
    }
    float* yb = y + b * v * c;
    for (int64_t i = 0; i < v; ++i) {
      const float* __restrict__ row = xb + i * c;
      float* __restrict__ out = yb + i * c;
      for (int64_t k = 0; k < c; ++k) out[k] = scale[k] * row[k] + shift[k];
    }
  }
}

// Gradients of NormEluForwardKernel from x, y and gy: gx [B, V, C], gmu and
// gsigma [B, C] (when sigma is given).
__attribute__((target_clones("avx512f", "avx2", "default"))) void
NormEluBackwardKernel(const float* __restrict__ x, const float* __restrict__ y,
                      const float* __restrict__ gy, int64_t batch, int64_t v,
                      int64_t c, const float* sigma, const float* mean,
                      const float* rstd, float* __restrict__ gx, float* gmu,
                      float* gsigma) {
  std::vector<double> s_ga(c), s_gan(c);
  std::vector<float> p_ga_v(c), p_gan_v(c), a_mean_v(c), an_mean_v(c), f_v(c);
  float* __restrict__ p_ga = p_ga_v.data();
  float* __restrict__ p_gan = p_gan_v.data();
  float* __restrict__ a_mean = a_mean_v.data();
  float* __restrict__ an_mean = an_mean_v.data();
  float* __restrict__ f = f_v.data();
  for (int64_t b = 0; b < batch; ++b) {
    const int64_t off = b * v * c;
    const float* m = mean + b * c;
    const float* r = rstd + b * c;
    std::fill(s_ga.begin(), s_ga.end(), 0.0);
    std::fill(s_gan.begin(), s_gan.end(), 0.0);
    for (int64_t v0 = 0; v0 < v; v0 += kBlock) {
      std::fill(p_ga, p_ga + c, 0.0f);
      std::fill(p_gan, p_gan + c, 0.0f);
      const int64_t v1 = std::min(v, v0 + kBlock);
      for (int64_t i = v0; i < v1; ++i) {
        const int64_t o = off + i * c;
        for (int64_t k = 0; k < c; ++k) {
          // dELU/da = 1 above 0, exp(a) = y + 1 below.
          const float yv = y[o + k];
          const float ga = gy[o + k] * (yv > 0.0f ? 1.0f : yv + 1.0f);
          const float n = (x[o + k] - m[k]) * r[k];
          p_ga[k] += ga;
          p_gan[k] += ga * n;
        }
      }
      for (int64_t k = 0; k < c; ++k) {
        s_ga[k] += p_ga[k];
        s_gan[k] += p_gan[k];
      }
    }
    // gx = r sigma (ga - mean(ga) - n mean(ga n)).
    for (int64_t k = 0; k < c; ++k) {
      a_mean[k] = static_cast<float>(s_ga[k] / v);
      an_mean[k] = static_cast<float>(s_gan[k] / v);
      const float g = sigma ? sigma[b * c + k] : 1.0f;
      f[k] = g * r[k];
      if (gmu) gmu[b * c + k] = static_cast<float>(s_ga[k]);
      if (gsigma) gsigma[b * c + k] = static_cast<float>(s_gan[k]);
    }
    for (int64_t i = 0; i < v; ++i) {
      const int64_t o = off + i * c;
      for (int64_t k = 0; k < c; ++k) {
        const float yv = y[o + k];
        const float ga = gy[o + k] * (yv > 0.0f ? 1.0f : yv + 1.0f);
        const float n = (x[o + k] - m[k]) * r[k];
        gx[o + k] = f[k] * (ga - a_mean[k] - n * an_mean[k]);
      }
    }
  }
}

// The same in ATen ops (differentiable): for double backward.
torch::Tensor NormEluComposite(const torch::Tensor& x, const torch::Tensor& mu,
                               const torch::Tensor& sigma, double eps) {
  torch::Tensor a = InstanceNormVertices(x, eps);
  if (sigma.defined()) a = a * sigma.unsqueeze(1) + mu.unsqueeze(1);
  return torch::elu(a);
}

struct NormEluFunction : public torch::autograd::Function<NormEluFunction> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& x,
                               const torch::Tensor& mu,
                               const torch::Tensor& sigma, double eps) {
    const torch::Tensor xc = x.contiguous();
    const int64_t b = xc.size(0), v = xc.size(1), c = xc.size(2);
    const bool ada = sigma.defined() && sigma.numel() > 0;
    const torch::Tensor muc = ada ? mu.contiguous() : mu;
    const torch::Tensor sc = ada ? sigma.contiguous() : sigma;
    torch::Tensor y = torch::empty_like(xc);
    torch::Tensor mean = torch::empty({b, c}, xc.options());
    torch::Tensor rstd = torch::empty({b, c}, xc.options());
    NormAffineKernel(
        xc.data_ptr<float>(), b, v, c, ada ? muc.data_ptr<float>() : nullptr,
        ada ? sc.data_ptr<float>() : nullptr, eps, y.data_ptr<float>(),
        mean.data_ptr<float>(), rstd.data_ptr<float>());
    at::elu_(y);
    if (ctx != nullptr) {
      ctx->save_for_backward({xc, y, muc, sc, mean, rstd});
      ctx->saved_data["eps"] = eps;
    }
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor &x = saved[0], &y = saved[1], &mu = saved[2],
                        &sigma = saved[3], &mean = saved[4], &rstd = saved[5];
    const double eps = ctx->saved_data["eps"].toDouble();
    const bool ada = sigma.defined() && sigma.numel() > 0;
    if (at::GradMode::is_enabled()) {
      // create_graph: differentiate the composite formula instead.
      std::vector<torch::Tensor> inputs;
      std::vector<int> slot;
      const torch::Tensor* all[3] = {&x, &mu, &sigma};
      for (int i = 0; i < (ada ? 3 : 1); ++i) {
        if (all[i]->defined() && all[i]->requires_grad()) {
          inputs.push_back(*all[i]);
          slot.push_back(i);
        }
      }
      variable_list out(4);
      if (inputs.empty()) return out;
      const torch::Tensor y2 = ada ? NormEluComposite(x, mu, sigma, eps)
                                   : NormEluComposite(x, {}, {}, eps);
      auto g = torch::autograd::grad({y2}, inputs, {grad[0]},
                                     /*retain_graph=*/true,
                                     /*create_graph=*/true,
                                     /*allow_unused=*/true);
      for (size_t i = 0; i < slot.size(); ++i) out[slot[i]] = g[i];
      return out;
    }
    const torch::Tensor gy = grad[0].contiguous();
    const int64_t b = x.size(0), v = x.size(1), c = x.size(2);
    torch::Tensor gx = torch::empty_like(x);
    torch::Tensor gmu, gsigma;
    if (ada) {
      gmu = torch::empty({b, c}, x.options());
      gsigma = torch::empty({b, c}, x.options());
    }
    NormEluBackwardKernel(
        x.data_ptr<float>(), y.data_ptr<float>(), gy.data_ptr<float>(), b, v, c,
        ada ? sigma.data_ptr<float>() : nullptr, mean.data_ptr<float>(),
        rstd.data_ptr<float>(), gx.data_ptr<float>(),
        ada ? gmu.data_ptr<float>() : nullptr,
        ada ? gsigma.data_ptr<float>() : nullptr);
    return {gx, gmu, gsigma, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor NormElu(const torch::Tensor& x, const torch::Tensor& mu,
                      const torch::Tensor& sigma, double eps) {
  TORCH_CHECK(x.dim() == 3 && x.scalar_type() == at::kFloat,
              "NormElu: expected [B, V, C] float32, got ", x.sizes());
  if (sigma.defined()) {
    TORCH_CHECK(mu.defined() && mu.sizes() == sigma.sizes() &&
                    sigma.dim() == 2 && sigma.size(0) == x.size(0) &&
                    sigma.size(1) == x.size(2),
                "NormElu: mu, sigma must be [B, C]");
  }
  const bool graph =
      at::GradMode::is_enabled() &&
      (x.requires_grad() ||
       (sigma.defined() && (sigma.requires_grad() || mu.requires_grad())));
  if (!graph) return NormEluFunction::forward(nullptr, x, mu, sigma, eps);
  if (!sigma.defined()) {
    // apply() needs defined tensors: empty ones stand for "no AdaIN".
    const torch::Tensor none = torch::empty({0}, x.options());
    return NormEluFunction::apply(x, none, none, eps);
  }
  return NormEluFunction::apply(x, mu, sigma, eps);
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
      x = NormElu(x);
      break;
    case Norm::kAdaIn:
      x = NormElu(x, mu, sigma);
      break;
    case Norm::kNone:
      x = torch::nn::functional::elu(x);
      break;
  }
  return options_.down && !down_folded_ ? CsrApply(x, *options_.down) : x;
}

SpiralResBlockImpl::SpiralResBlockImpl(
    int64_t channels, std::shared_ptr<const CsrOperator> spiral, int64_t length,
    Norm norm) {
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
