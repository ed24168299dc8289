#include "trainer/presets.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

// What quick and default add to the paper (docs/training.md): codes sized for
// the data's identity space, linear paths initialized from PCA of the
// identities and from the classes' mean offsets (the local expression
// basis), the paired transfer loss, and a decaying learning rate.
void SetDefaultObjective(TrainOptions& o) {
  o.generator.content_dim = 96;
  o.generator.style_dim = 32;
  o.class_expression_basis = true;
  o.generator.linear_path = true;
  o.generator.identity_frames = true;
  o.generator.identity_frames_level = 1;
  o.generator.residual = true;
  o.weights.pair = 1.0;
  o.lr = 1e-3;
  o.lr_final_fraction = 0.05;
  o.lr_warmup_steps = 200;
}

absl::Status OutOfRange(const char* flag, const char* range) {
  return absl::InvalidArgumentError(
      absl::StrCat("--", flag, " must be ", range));
}

absl::Status CheckOverrides(const TrainOverrides& o) {
  if (o.steps && *o.steps < 0) return OutOfRange("steps", ">= 0");
  if (o.batch && *o.batch < 1) return OutOfRange("batch", ">= 1");
  if (o.lr && !(*o.lr > 0)) return OutOfRange("lr", "> 0");
  if (o.content_dim && *o.content_dim < 1) {
    return OutOfRange("content-dim", ">= 1");
  }
  if (o.style_dim && *o.style_dim < 1) return OutOfRange("style-dim", ">= 1");
  if (o.pair_weight && !(*o.pair_weight >= 0)) {
    return OutOfRange("pair-weight", ">= 0");
  }
  if (o.pair_class_balance && !(*o.pair_class_balance >= 0)) {
    return OutOfRange("pair-class-balance", ">= 0");
  }
  if (o.laplacian_weight && !(*o.laplacian_weight >= 0)) {
    return OutOfRange("laplacian-weight", ">= 0");
  }
  if (o.adv_weight && !(*o.adv_weight >= 0)) {
    return OutOfRange("adv-weight", ">= 0");
  }
  if (o.feat_weight && !(*o.feat_weight >= 0)) {
    return OutOfRange("feat-weight", ">= 0");
  }
  if (o.lr_final_fraction && !(*o.lr_final_fraction > 0)) {
    return OutOfRange("lr-final", "> 0");
  }
  return absl::OkStatus();
}

template <typename T, typename U>
void Replace(const std::optional<T>& value, U* field) {
  if (value) *field = *value;
}

}  // namespace

absl::StatusOr<TrainOptions> PresetOptions(const std::string& preset) {
  TrainOptions o;
  if (preset == "smoke") {  // CI: seconds, checks the plumbing
    o.generator.channels = {8, 8, 8, 16};
    o.discriminator.channels = {8, 8, 8, 16};
    o.generator.hidden = 32;
    o.generator.mapping = {32, 16};
    o.batch = 4;
    o.steps = 40;
    o.log_every = 5;
    o.eval_triplets = 2;
  } else if (preset == "quick") {
    o.generator.channels = {16, 16, 16, 32};
    o.discriminator.channels = {16, 16, 16, 32};
    o.batch = 8;
    o.steps = 2500;
    o.log_every = 25;
    o.eval_every = 500;
    SetDefaultObjective(o);
  } else if (preset == "default") {
    // The quick network, 5.6x longer: ~75 min at the ~25 samples/s of this
    // 2-core machine (docs/training.md).
    o.generator.channels = {16, 16, 16, 32};
    o.discriminator.channels = {16, 16, 16, 32};
    o.batch = 8;
    o.steps = 14000;
    o.log_every = 50;
    o.eval_every = 1000;
    SetDefaultObjective(o);
  } else if (preset == "paper") {  // the paper's network and objective as is
    o.generator.content_dim = 20;  // the paper's FaceScape sizes: 20 + 5
    o.generator.style_dim = 5;
    o.batch = 8;
    o.steps = 5000;
    o.log_every = 50;
    o.eval_every = 1000;
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown preset \"", preset, "\" (smoke, quick, default, paper)"));
  }
  return o;
}

bool SizeStyleCode(int num_classes, const TrainOverrides& overrides,
                   TrainOptions* options) {
  if (!options->class_expression_basis || overrides.style_dim) return false;
  const int64_t wanted = num_classes - 1 + kStyleFreeModes;
  if (options->generator.style_dim >= wanted) return false;
  options->generator.style_dim = (wanted + 7) / 8 * 8;
  return true;
}

absl::Status ApplyOverrides(const TrainOverrides& o, TrainOptions* options) {
  RETURN_IF_ERROR(CheckOverrides(o));
  TrainOptions t = *options;
  Replace(o.steps, &t.steps);
  Replace(o.batch, &t.batch);
  Replace(o.lr, &t.lr);
  Replace(o.content_dim, &t.generator.content_dim);
  Replace(o.style_dim, &t.generator.style_dim);
  Replace(o.linear_path, &t.generator.linear_path);
  Replace(o.identity_frames, &t.generator.identity_frames);
  Replace(o.residual, &t.generator.residual);
  Replace(o.pair_weight, &t.weights.pair);
  Replace(o.pair_class_balance, &t.weights.pair_class_balance);
  Replace(o.laplacian_weight, &t.weights.laplacian);
  Replace(o.laplacian_of_change, &t.weights.laplacian_of_change);
  Replace(o.class_expression_basis, &t.class_expression_basis);
  Replace(o.adv_weight, &t.weights.adv);
  Replace(o.feat_weight, &t.weights.feat);
  Replace(o.lr_final_fraction, &t.lr_final_fraction);
  if (t.generator.identity_frames && !t.generator.linear_path) {
    return absl::InvalidArgumentError(
        "--identity-frames 1 needs the linear path (--linear-path 1)");
  }
  *options = std::move(t);
  return absl::OkStatus();
}

}  // namespace facetune::trainer
