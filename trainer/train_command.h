// `facetune-train train`: dataset -> trained generator -> model bundle and
// evaluation report, with presets sized for this 2-core machine.
#ifndef FACETUNE_TRAINER_TRAIN_COMMAND_H_
#define FACETUNE_TRAINER_TRAIN_COMMAND_H_

#include <cstdint>
#include <string>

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
  uint64_t seed = 0;
  int threads = 2;
  bool resume = false;           // continue from <out>/checkpoint.pt
  std::string device = "cpu";    // this libtorch build has no CUDA
  double test_fraction = 0.1;    // as eval-baselines
  uint64_t split_seed = 7;
  int eval_triplets = 50;        // per expression, final evaluation
  std::string model_name = "ict-coupled";
  std::string command_line;
};

absl::Status RunTrain(const TrainCommandOptions& options);

}  // namespace facetune

#endif  // FACETUNE_TRAINER_TRAIN_COMMAND_H_
