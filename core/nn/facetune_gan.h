// The FaceTuneGAN networks (Olivier, Baert et al. 2021) in libtorch:
// content encoder (InstanceNorm), style encoder (mean over vertices), mapping
// MLP to AdaIN parameters, AdaIN decoder, and the FUNIT multi-task
// discriminator. Inputs are normalized positions [B, V, 3] float32.
//
// Thread-safety: modules are not thread-safe for training; for inference use
// one module per thread or guard with InferenceMode and no parameter writes
// (forward() is then safe to call concurrently).
#ifndef FACETUNE_CORE_NN_FACETUNE_GAN_H_
#define FACETUNE_CORE_NN_FACETUNE_GAN_H_

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/nn/csr_op.h"
#include "core/nn/layers.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"

namespace facetune {

// The operators of a mesh hierarchy, shared by every network built on it.
struct NetTopology {
  std::vector<int64_t> sizes;  // vertices per level, [levels + 1], input first
  int64_t spiral_length = 9;
  std::vector<std::shared_ptr<const CsrOperator>> spirals;      // [levels + 1]
  std::vector<std::shared_ptr<const CsrOperator>> spiral_sums;  // [levels + 1]
  std::vector<std::shared_ptr<const CsrOperator>> down;  // [levels], l -> l+1
  std::vector<std::shared_ptr<const CsrOperator>> up;    // [levels], l+1 -> l
};

// InvalidArgument if the spirals do not match the hierarchy's levels.
absl::StatusOr<std::shared_ptr<const NetTopology>> MakeNetTopology(
    const MeshHierarchy& hierarchy, const std::vector<Spirals>& spirals);

// SpiralConvOptions for level `level` of `t` (with its spiral sum).
SpiralConvOptions ConvAt(const NetTopology& t, int64_t level, int64_t in,
                         int64_t out);

struct GeneratorOptions {
  std::vector<int64_t> channels = {32, 32, 32, 64};  // per down-sampling level
  int64_t content_dim = 4;  // paper's CoMA comparison: 4 + 4; FaceScape: 20 + 5
  int64_t style_dim = 4;
  int64_t hidden = 128;                           // encoder MLP width
  std::vector<int64_t> mapping = {128, 128, 16};  // style -> AdaIN MLP widths
  // Our extension (off = the paper's network): a fixed linear morphable
  // model beside the spiral networks. Input -> content code, input -> style
  // code, content code -> output and style code -> output are sums of the
  // spiral paths and dense linear maps held as buffers (not trained), set by
  // InitLinearPath() from PCA of the training identities and expression
  // offsets. The spiral networks learn what the linear model cannot: codes
  // invariant to the other factor and the morphology-dependent expression.
  // docs/training.md measures it.
  bool linear_path = false;
  // Our extension, needs linear_path (off = the plain linear path): identity
  // frames. The linear expression offsets d = lin_s * style are mapped per
  // vertex through (I + A_v(content)), A_v a 3x3 matrix linear in the content
  // code, predicted on hierarchy level `identity_frames_level` (smooth) and
  // barycentrically up-sampled to the template. This is the structure of
  // deformation transfer (an expression's displacement lives in the face's
  // local frame, scaled and rotated with its morphology), learned instead of
  // derived from triangles. Starts at A = 0, i.e. the linear path.
  bool identity_frames = false;
  int64_t identity_frames_level = 1;  // 0 = template, <= hierarchy levels
  // How the model is used, not its forward pass (FaceModel, the trainer's
  // paired loss and evaluation): residual translation. The result of
  // translating face x (content c, own style s_x) to style s is
  // x + decode(c, s) - decode(c, s_x), so that whatever the codes cannot hold
  // of the input face is kept exactly and the network only predicts the
  // change of expression. False: decode(c, s) (the paper).
  bool residual = false;
};

class GeneratorImpl : public torch::nn::Module {
 public:
  GeneratorImpl(std::shared_ptr<const NetTopology> topology,
                GeneratorOptions options);
  torch::Tensor content(const torch::Tensor& x);  // [B, V, 3] -> [B, content]
  torch::Tensor style(const torch::Tensor& x);    // [B, V, 3] -> [B, style]
  // [B, content], [B, style] -> [B, V, 3]
  torch::Tensor decode(const torch::Tensor& content,
                       const torch::Tensor& style);
  // The change of the decoded mesh when one content's style goes from `from`
  // to `to`: decode(c, to) - decode(c, from), [B, V, 3] normalized, with
  // content [M, content], to [B, style] and from [M, style], M = B or 1
  // (broadcast). What residual translation adds to the input face. The spiral
  // decoder runs once at batch B + M; the linear path's content term cancels
  // and is never computed, its style and frame terms are applied once to
  // to - from. Equal to the difference of two decodes up to float rounding.
  torch::Tensor decode_change(const torch::Tensor& content,
                              const torch::Tensor& to,
                              const torch::Tensor& from);
  const GeneratorOptions& options() const { return options_; }
  int64_t num_adain_params() const { return num_adain_; }

  // Starts the linear paths as the least-squares linear model
  // x ≈ Iᵀa + Eᵀb: `identity` [k, V * 3] and `expression` [m, V * 3] float32
  // modes in normalized coordinates (scaled so that codes are ~ N(0, 1)) (k <=
  // content_dim, m <= style_dim, together linearly independent) are the
  // decoders' bases, and the rows of the pseudo-inverse of [I; E]ᵀ the
  // encoders, so that a = content(x) and b = style(x); missing rows stay zero.
  // Zeroes the spiral content and style heads and the output layer, so that
  // before training the generator is exactly that linear model (transfer =
  // offset copying within the bases). FailedPrecondition without linear_path;
  // InvalidArgument on a bad shape.
  absl::Status InitLinearPath(const torch::Tensor& identity,
                              const torch::Tensor& expression);

 private:
  std::shared_ptr<const NetTopology> topo_;
  GeneratorOptions options_;
  std::vector<SpiralBlock> enc_c_, enc_s_, dec_;
  std::vector<SpiralResBlock> res_c_, res_d_;
  torch::nn::Sequential fc_c_{nullptr}, fc_s_{nullptr}, map_{nullptr};
  torch::nn::Linear fc_d_{nullptr};
  // Linear paths (buffers, [out, in] float32); undefined without linear_path.
  torch::Tensor lin_c_;  // [content, V * 3]
  torch::Tensor lin_e_;  // [style, V * 3]
  torch::Tensor lin_d_;  // [V * 3, content]
  torch::Tensor lin_s_;  // [V * 3, style]
  // Identity frames: content -> A on the frames level, [V_l * 9] per code.
  torch::nn::Linear frames_{nullptr};
  SpiralConv out_{nullptr};
  int64_t num_adain_ = 0;

  // decode() without the linear path: the spiral decoder, [B, V, 3].
  torch::Tensor DecodeSpiral(const torch::Tensor& content,
                             const torch::Tensor& style);
  // The identity frames' term A(c) d for linear offsets d [B, V, 3] and
  // content [B or 1, content]: [B, V, 3].
  torch::Tensor FrameTerm(const torch::Tensor& content, const torch::Tensor& d);
};
TORCH_MODULE(Generator);

struct DiscriminatorOptions {
  std::vector<int64_t> channels = {32, 32, 32, 64};
  int64_t feature_dim = 64;  // the layer feature matching compares
  int64_t num_classes = 20;  // one logit per expression class
};

class DiscriminatorImpl : public torch::nn::Module {
 public:
  DiscriminatorImpl(std::shared_ptr<const NetTopology> topology,
                    DiscriminatorOptions options);
  // [B, V, 3] -> logits [B, classes] and features [B, feature_dim].
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x);

 private:
  std::vector<SpiralBlock> blocks_;
  torch::nn::Linear feat_{nullptr}, cls_{nullptr};
  int64_t last_vertices_ = 0, last_channels_ = 0;
};
TORCH_MODULE(Discriminator);

}  // namespace facetune

#endif  // FACETUNE_CORE_NN_FACETUNE_GAN_H_
