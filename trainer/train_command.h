// `facetune-train train`: dataset -> trained generator -> model bundle and
// evaluation report, with presets sized for this 2-core machine.
#ifndef FACETUNE_TRAINER_TRAIN_COMMAND_H_
#define FACETUNE_TRAINER_TRAIN_COMMAND_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/eval/metrics.h"
#include "trainer/presets.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct TrainCommandOptions {
  std::string data_dir;  // FaceScape layout (e.g. facetune-train synth)
  std::string out_dir;   // model.ftb, report.md/json, train.csv, checkpoint.pt
  std::string preset = "default";  // smoke | quick | default | paper
  TrainOverrides overrides;        // of the preset's fields
  uint64_t seed = 0;
  int threads = 2;
  bool resume = false;  // continue from <out>/checkpoint.pt
  // Steps between checkpoints; 0: the preset's, else a tenth of the run
  // (at least 50). One is also written at the end.
  int64_t checkpoint_every = 0;
  std::string device = "cpu";  // this libtorch build has no CUDA
  // As eval-baselines; split.triplets are the final evaluation's.
  SplitOptions split;
  std::string model_name = "ict-coupled";
  // Expression classes left out of training (unseen-style transfer, reported
  // separately); never "neutral".
  std::vector<std::string> holdout_expressions;
  std::string command_line;
};

absl::Status RunTrain(const TrainCommandOptions& options);

// Class indices of `names` in `dataset`; InvalidArgument naming the classes
// for an unknown name or "neutral".
absl::StatusOr<std::vector<int>> ClassIndices(
    const Dataset& dataset, const std::vector<std::string>& names);
// One line comparing the net with offset copy on the `unseen` classes and on
// the others; empty when `unseen` is empty.
std::string UnseenSummary(const Dataset& dataset,
                          const std::vector<int>& unseen,
                          const ErrorSummary& net, const ErrorSummary& offset);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_TRAIN_COMMAND_H_
