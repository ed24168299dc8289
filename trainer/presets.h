// Training presets sized for this 2-core machine (docs/training.md) and the
// command line's overrides of a preset's fields.
#ifndef FACETUNE_TRAINER_PRESETS_H_
#define FACETUNE_TRAINER_PRESETS_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "trainer/train_options.h"

namespace facetune::trainer {

// "smoke" (CI, seconds), "quick", "default" (ours), "paper" (the paper's
// network and objective as is). Unknown name: InvalidArgument.
absl::StatusOr<TrainOptions> PresetOptions(const std::string& preset);

// Fields of a preset to replace; each one set replaces the preset's value.
struct TrainOverrides {
  std::optional<int64_t> steps;        // >= 0
  std::optional<int64_t> batch;        // >= 1
  std::optional<double> lr;            // > 0
  std::optional<int64_t> content_dim;  // >= 1
  std::optional<int64_t> style_dim;    // >= 1
  std::optional<bool> linear_path;
  std::optional<bool> identity_frames;  // needs the linear path
  std::optional<bool> residual;
  std::optional<double> pair_weight;         // >= 0
  std::optional<double> pair_class_balance;  // >= 0
  std::optional<double> laplacian_weight;    // >= 0
  std::optional<bool> laplacian_of_change;
  std::optional<bool> class_expression_basis;
  std::optional<double> adv_weight;         // >= 0
  std::optional<double> feat_weight;        // >= 0
  std::optional<double> lr_final_fraction;  // > 0
};

// Replaces the fields of `options` that `overrides` sets. InvalidArgument,
// naming the flag, for a value outside the field's range (above) and for
// identity frames without the linear path; `options` is then unchanged.
absl::Status ApplyOverrides(const TrainOverrides& overrides,
                            TrainOptions* options);

// With the local class basis (class_expression_basis) the style code holds
// each expression class's mean offset, then kStyleFreeModes or more free
// modes. For data with more classes than that fits and no --style-dim,
// style_dim grows to 8 * ceil((classes - 1 + kStyleFreeModes) / 8):
// FaceScape's 20 classes keep the presets' 32, the ICT shape set's 54 get
// 64. Returns whether it changed style_dim.
inline constexpr int64_t kStyleFreeModes = 8;
bool SizeStyleCode(int num_classes, const TrainOverrides& overrides,
                   TrainOptions* options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_PRESETS_H_
