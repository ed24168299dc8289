// `facetune-train class-support`: adds GenerateRig's class support
// (ClassSupportWeights, core/data/dataset.h) to a bundle trained before
// `train` stored it, from the training subjects of the split the bundle
// stores, on the dataset it was trained on (its fingerprint must match).
// Weights are untouched; the bundle is written atomically to out_path.
#ifndef FACETUNE_TRAINER_CLASS_SUPPORT_COMMAND_H_
#define FACETUNE_TRAINER_CLASS_SUPPORT_COMMAND_H_

#include <string>

#include "absl/status/status.h"

namespace facetune::trainer {

struct ClassSupportCommandOptions {
  std::string model_path;  // the bundle
  std::string data_dir;    // the dataset it was trained on
  std::string out_path;    // the bundle with its class support
  int threads = 2;
};

absl::Status RunClassSupport(const ClassSupportCommandOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_CLASS_SUPPORT_COMMAND_H_
