#include "core/nn/facetune_gan.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/modules/activation.h>

#include "absl/strings/str_cat.h"

namespace facetune {
namespace {

torch::nn::Sequential Mlp(int64_t in, const std::vector<int64_t>& widths,
                          int64_t out) {
  torch::nn::Sequential s;
  int64_t prev = in;
  for (int64_t w : widths) {
    s->push_back(torch::nn::Linear(prev, w));
    s->push_back(torch::nn::ReLU());
    prev = w;
  }
  s->push_back(torch::nn::Linear(prev, out));
  return s;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const NetTopology>> MakeNetTopology(
    const MeshHierarchy& h, const std::vector<Spirals>& spirals) {
  if (spirals.size() != h.levels.size() + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "need ", h.levels.size() + 1, " spiral sets, got ", spirals.size()));
  }
  auto t = std::make_shared<NetTopology>();
  t->spiral_length = spirals[0].length;
  for (size_t l = 0; l <= h.levels.size(); ++l) {
    if (spirals[l].num_vertices() != h.MeshAt(l).num_vertices() ||
        spirals[l].length != t->spiral_length) {
      return absl::InvalidArgumentError(
          absl::StrCat("spirals of level ", l, " do not match the hierarchy"));
    }
    t->sizes.push_back(h.MeshAt(l).num_vertices());
    t->spirals.push_back(MakeSpiralCsr(spirals[l]));
    t->spiral_sums.push_back(MakeSpiralSumCsr(spirals[l]));
  }
  for (const HierarchyLevel& level : h.levels) {
    auto down = MakeCsr(level.down);
    if (!down.ok()) return down.status();
    auto up = MakeCsr(level.up);
    if (!up.ok()) return up.status();
    t->down.push_back(*down);
    t->up.push_back(*up);
  }
  return std::shared_ptr<const NetTopology>(std::move(t));
}

SpiralConvOptions ConvAt(const NetTopology& t, int64_t level, int64_t in,
                         int64_t out) {
  SpiralConvOptions o(in, out, t.spirals[level], t.spiral_length);
  o.spiral_sum = t.spiral_sums[level];
  return o;
}

GeneratorImpl::GeneratorImpl(std::shared_ptr<const NetTopology> topology,
                             GeneratorOptions options)
    : topo_(std::move(topology)), options_(std::move(options)) {
  const auto& ch = options_.channels;
  const int64_t levels = static_cast<int64_t>(ch.size());
  TORCH_CHECK(levels >= 1 && levels <= static_cast<int64_t>(topo_->down.size()),
              "Generator: ", levels, " channel levels but the hierarchy has ",
              topo_->down.size());
  const int64_t len = topo_->spiral_length;
  const int64_t c_last = ch.back();
  const int64_t v_last = topo_->sizes[levels];
  for (int64_t i = 0; i < levels; ++i) {
    const int64_t cin = i == 0 ? 3 : ch[i - 1];
    SpiralBlockOptions c(ConvAt(*topo_, i, cin, ch[i]));
    c.down = topo_->down[i];
    SpiralBlockOptions s = c;
    c.norm = Norm::kInstance;
    enc_c_.push_back(register_module(absl::StrCat("enc_c", i), SpiralBlock(c)));
    enc_s_.push_back(register_module(absl::StrCat("enc_s", i), SpiralBlock(s)));
  }
  for (int i = 0; i < 2; ++i) {
    res_c_.push_back(register_module(
        absl::StrCat("res_c", i),
        SpiralResBlock(c_last, topo_->spirals[levels], len, Norm::kInstance)));
    res_d_.push_back(register_module(
        absl::StrCat("res_d", i),
        SpiralResBlock(c_last, topo_->spirals[levels], len, Norm::kAdaIn)));
  }
  fc_c_ = register_module(
      "fc_c", Mlp(v_last * c_last, {options_.hidden}, options_.content_dim));
  fc_s_ = register_module("fc_s",
                          Mlp(c_last, {options_.hidden}, options_.style_dim));
  fc_d_ = register_module(
      "fc_d", torch::nn::Linear(options_.content_dim, v_last * c_last));
  // Decoder: level L -> 0, channels reversed; AdaIN on the first block.
  int64_t cin = c_last;
  int64_t first_out = 0;
  for (int64_t i = 0; i < levels; ++i) {
    const int64_t level = levels - 1 - i;  // output level of this block
    const int64_t cout = level > 0 ? ch[level - 1] : ch[0];
    SpiralBlockOptions d(ConvAt(*topo_, level, cin, cout));
    d.up = topo_->up[level];
    d.norm = i == 0 ? Norm::kAdaIn : Norm::kNone;
    if (i == 0) first_out = cout;
    dec_.push_back(register_module(absl::StrCat("dec", i), SpiralBlock(d)));
    cin = cout;
  }
  out_ = register_module("out", SpiralConv(ConvAt(*topo_, 0, cin, 3)));
  // (mu, sigma) for the 4 blocks of the two res blocks, then the first block.
  num_adain_ = 4 * 2 * c_last + 2 * first_out;
  map_ = register_module("map",
                         Mlp(options_.style_dim, options_.mapping, num_adain_));
  if (options_.linear_path) {
    const int64_t flat = topo_->sizes[0] * 3;
    const int64_t c = options_.content_dim, s = options_.style_dim;
    lin_c_ = register_buffer("lin_c", torch::zeros({c, flat}));
    lin_e_ = register_buffer("lin_e", torch::zeros({s, flat}));
    lin_d_ = register_buffer("lin_d", torch::zeros({flat, c}));
    lin_s_ = register_buffer("lin_s", torch::zeros({flat, s}));
  }
  if (options_.identity_frames) {
    const int64_t level = options_.identity_frames_level;
    TORCH_CHECK(options_.linear_path,
                "Generator: identity frames need the linear path");
    TORCH_CHECK(level >= 0 && level < static_cast<int64_t>(topo_->sizes.size()),
                "Generator: identity frames level ", level,
                " is not in the hierarchy");
    frames_ = register_module(
        "frames",
        torch::nn::Linear(options_.content_dim, topo_->sizes[level] * 9));
    torch::NoGradGuard ng;
    frames_->weight.zero_();
    frames_->bias.zero_();
  }
}

absl::Status GeneratorImpl::InitLinearPath(const torch::Tensor& identity,
                                           const torch::Tensor& expression) {
  if (!options_.linear_path) {
    return absl::FailedPreconditionError("the generator has no linear path");
  }
  const int64_t flat = topo_->sizes[0] * 3;
  auto bad = [flat](const torch::Tensor& b, int64_t max) {
    return b.dim() != 2 || b.size(1) != flat || b.size(0) > max;
  };
  if (bad(identity, options_.content_dim) ||
      bad(expression, options_.style_dim)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "linear path bases must be [<= ", options_.content_dim, ", ", flat,
        "] and [<= ", options_.style_dim, ", ", flat, "]"));
  }
  torch::NoGradGuard ng;
  const int64_t k = identity.size(0), m = expression.size(0);
  const torch::Tensor b =
      torch::cat({identity, expression}, 0).to(torch::kDouble);
  // Encoders: (B Bᵀ)⁻¹ B, [k + m, V * 3], for linearly independent rows.
  const torch::Tensor gram = b.matmul(b.t());
  const torch::Tensor eig = torch::linalg_eigvalsh(gram);  // ascending
  if (k + m > 0 && !(eig[0].item<double>() > 1e-10 * eig[-1].item<double>() &&
                     eig[-1].item<double>() > 0)) {
    return absl::InvalidArgumentError(
        "linear path bases are degenerate (rows not linearly independent)");
  }
  const torch::Tensor enc = torch::linalg_solve(gram, b).to(torch::kFloat);
  for (torch::Tensor* l : {&lin_c_, &lin_d_, &lin_e_, &lin_s_}) l->zero_();
  lin_c_.narrow(0, 0, k).copy_(enc.narrow(0, 0, k));
  lin_e_.narrow(0, 0, m).copy_(enc.narrow(0, k, m));
  lin_d_.narrow(1, 0, k).copy_(identity.t());
  lin_s_.narrow(1, 0, m).copy_(expression.t());
  for (auto* mlp : {&fc_c_, &fc_s_}) {
    auto* head = (*mlp)->ptr((*mlp)->size() - 1)->as<torch::nn::Linear>();
    head->weight.zero_();
    head->bias.zero_();
  }
  for (auto& p : out_->parameters()) p.zero_();
  if (frames_) {
    frames_->weight.zero_();
    frames_->bias.zero_();
  }
  return absl::OkStatus();
}

namespace {
// x [B, K] times w [N, K] transposed: [B, N] float32. A single row goes
// through matrix-vector multiplication: OpenBLAS's sgemm copies (packs) the
// whole weight on every call, which for the linear paths' [V * 3, k]
// matrices at batch 1 costs more than the multiplication itself.
torch::Tensor MatmulT(const torch::Tensor& x, const torch::Tensor& w) {
  if (x.size(0) == 1) return torch::mv(w, x[0]).unsqueeze(0);
  return x.matmul(w.t());
}
}  // namespace

torch::Tensor GeneratorImpl::content(const torch::Tensor& input) {
  torch::Tensor x = input;
  for (auto& b : enc_c_) x = b(x);
  for (auto& r : res_c_) x = r(x);
  torch::Tensor c = fc_c_->forward(x.flatten(1));
  if (lin_c_.defined()) c = c + MatmulT(input.flatten(1), lin_c_);
  return c;
}

torch::Tensor GeneratorImpl::style(const torch::Tensor& input) {
  torch::Tensor x = input;
  for (auto& b : enc_s_) x = b(x);
  torch::Tensor s = fc_s_->forward(x.mean(1));
  if (lin_e_.defined()) s = s + MatmulT(input.flatten(1), lin_e_);
  return s;
}

torch::Tensor GeneratorImpl::DecodeSpiral(const torch::Tensor& content,
                                          const torch::Tensor& style) {
  const int64_t levels = static_cast<int64_t>(options_.channels.size());
  const int64_t c = options_.channels.back();
  const torch::Tensor p = map_->forward(style);  // [B, num_adain]
  auto slice = [&](int64_t k, int64_t n) { return p.narrow(1, k, n); };
  torch::Tensor x = fc_d_(content).view({-1, topo_->sizes[levels], c});
  int64_t k = 0;
  for (auto& r : res_d_) {
    x = r(x, slice(k, c), slice(k + c, c), slice(k + 2 * c, c),
          slice(k + 3 * c, c));
    k += 4 * c;
  }
  const int64_t c0 = dec_[0]->out_channels();
  x = dec_[0](x, slice(k, c0), slice(k + c0, c0));
  for (size_t i = 1; i < dec_.size(); ++i) x = dec_[i](x);
  return out_(x);
}

torch::Tensor GeneratorImpl::FrameTerm(const torch::Tensor& content,
                                       const torch::Tensor& d) {
  const int64_t level = options_.identity_frames_level;
  torch::Tensor a = (MatmulT(content, frames_->weight) + frames_->bias)
                        .view({-1, topo_->sizes[level], 9});
  for (int64_t l = level - 1; l >= 0; --l) a = CsrApply(a, *topo_->up[l]);
  // [B or 1, V, 3, 3] x [B, V, 3] -> [B, V, 3]
  return (a.view({a.size(0), a.size(1), 3, 3}) * d.unsqueeze(2)).sum(3);
}

torch::Tensor GeneratorImpl::decode(const torch::Tensor& content,
                                    const torch::Tensor& style) {
  torch::Tensor x = DecodeSpiral(content, style);
  if (lin_d_.defined()) {
    const torch::Tensor d = MatmulT(style, lin_s_).view_as(x);  // [B, V, 3]
    x = x + MatmulT(content, lin_d_).view_as(x) + d;
    if (frames_) x = x + FrameTerm(content, d);
  }
  return x;
}

torch::Tensor GeneratorImpl::decode_change(const torch::Tensor& content,
                                           const torch::Tensor& to,
                                           const torch::Tensor& from) {
  const int64_t b = to.size(0), m = from.size(0);
  TORCH_CHECK(content.size(0) == m && (m == b || m == 1),
              "decode_change: content and from must have B or 1 rows");
  const torch::Tensor y =
      DecodeSpiral(torch::cat({content.expand({b, content.size(1)}), content}),
                   torch::cat({to, from}));
  torch::Tensor x = y.narrow(0, 0, b) - y.narrow(0, b, m);
  if (lin_s_.defined()) {
    const torch::Tensor d = MatmulT(to - from, lin_s_).view_as(x);
    x = x + d;
    if (frames_) x = x + FrameTerm(content, d);
  }
  return x;
}

DiscriminatorImpl::DiscriminatorImpl(std::shared_ptr<const NetTopology> topo,
                                     DiscriminatorOptions options) {
  const auto& ch = options.channels;
  const int64_t levels = static_cast<int64_t>(ch.size());
  TORCH_CHECK(levels >= 1 && levels <= static_cast<int64_t>(topo->down.size()),
              "Discriminator: too many levels");
  for (int64_t i = 0; i < levels; ++i) {
    SpiralBlockOptions o(ConvAt(*topo, i, i == 0 ? 3 : ch[i - 1], ch[i]));
    o.down = topo->down[i];
    blocks_.push_back(
        register_module(absl::StrCat("block", i), SpiralBlock(o)));
  }
  last_vertices_ = topo->sizes[levels];
  last_channels_ = ch.back();
  feat_ = register_module(
      "feat",
      torch::nn::Linear(last_vertices_ * last_channels_, options.feature_dim));
  cls_ = register_module(
      "cls", torch::nn::Linear(options.feature_dim, options.num_classes));
}

std::pair<torch::Tensor, torch::Tensor> DiscriminatorImpl::forward(
    const torch::Tensor& input) {
  torch::Tensor x = input;
  for (auto& b : blocks_) x = b(x);
  const torch::Tensor f = torch::relu(feat_(x.flatten(1)));
  return {cls_(f), f};
}

}  // namespace facetune
