// `facetune-train tune-rig`: fits a bundle's class codes (and optionally its
// decoder) to GenerateRig's objective on the training subjects of the split
// it stores (trainer/rig_tuning.h), on the dataset it was trained on (its
// fingerprint must match). Writes the tuned bundle atomically to out_path;
// score it with eval-rig --split val before shipping it.
#ifndef FACETUNE_TRAINER_TUNE_RIG_COMMAND_H_
#define FACETUNE_TRAINER_TUNE_RIG_COMMAND_H_

#include <string>

#include "absl/status/status.h"
#include "trainer/rig_tuning.h"

namespace facetune::trainer {

struct TuneRigCommandOptions {
  std::string model_path;  // the bundle (float32 weights)
  std::string data_dir;    // the dataset it was trained on
  std::string out_path;    // the tuned bundle
  RigTuningOptions tuning;
};

absl::Status RunTuneRig(const TuneRigCommandOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_TUNE_RIG_COMMAND_H_
