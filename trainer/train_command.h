// `facetune-train train`: dataset -> trained generator -> model bundle and
// evaluation report, with presets sized for this 2-core machine.
#ifndef FACETUNE_TRAINER_TRAIN_COMMAND_H_
#define FACETUNE_TRAINER_TRAIN_COMMAND_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "trainer/training.h"

namespace facetune {

struct TrainCommandOptions {
  std::string data_dir;          // FaceScape layout (e.g. facetune-train synth)
  std::string out_dir;           // model.ftb, report.md/json, train.csv, checkpoint.pt
  std::string preset = "default";  // smoke | quick | default
  int64_t steps = -1;            // override the preset's; -1: keep
  int64_t batch = -1;
  double lr = -1;                // override the preset's Adam learning rate
  // Overrides of the preset's model and objective; -1: keep.
  int64_t content_dim = -1;
  int64_t style_dim = -1;
  int linear_path = -1;          // 0 or 1
  int identity_frames = -1;      // 0 or 1
  int residual = -1;             // 0 or 1
  double pair_weight = -1;
  double pair_class_balance = -1;  // exponent p; < 0: the preset's
  double laplacian_weight = -1;    // < 0: the preset's
  std::string laplacian_target;    // "mesh" or "change"; empty: the preset's
  std::string expression_basis;    // "pca" or "classes"; empty: the preset's
  double adv_weight = -1;
  double feat_weight = -1;
  double lr_final_fraction = -1;
  uint64_t seed = 0;
  int threads = 2;
  bool resume = false;           // continue from <out>/checkpoint.pt
  std::string device = "cpu";    // this libtorch build has no CUDA
  double test_fraction = 0.1;    // as eval-baselines
  uint64_t split_seed = 7;
  int eval_triplets = 50;        // per expression, final evaluation
  std::string model_name = "ict-coupled";
  // Expression classes left out of training (unseen-style transfer, reported
  // separately); never "neutral".
  std::vector<std::string> holdout_expressions;
  std::string command_line;
};

absl::Status RunTrain(const TrainCommandOptions& options);

// Class indices of `names` in `dataset`; InvalidArgument naming the classes
// for an unknown name or "neutral".
absl::StatusOr<std::vector<int>> ClassIndices(const Dataset& dataset,
                                              const std::vector<std::string>& names);
// One line comparing the net with offset copy on the `unseen` classes and on
// the others; empty when `unseen` is empty.
std::string UnseenSummary(const Dataset& dataset, const std::vector<int>& unseen,
                          const ErrorSummary& net, const ErrorSummary& offset);

}  // namespace facetune

#endif  // FACETUNE_TRAINER_TRAIN_COMMAND_H_
