// FaceTuneGAN training (paper Eqs. 5-10) in libtorch: the losses, one
// discriminator + generator update, and the loop with logging, periodic
// held-out evaluation and atomic checkpoints.
//
// Positions enter the networks normalized per vertex ((x - mean) / std with
// the training split's statistics); every geometric loss (reconstruction,
// cycle, Laplacian) is computed on de-normalized millimetres, so the
// reconstruction loss is the paper's AVD.
#ifndef FACETUNE_TRAINER_TRAINING_H_
#define FACETUNE_TRAINER_TRAINING_H_

#include <torch/nn/module.h>
#include <torch/optim/adam.h>

#include <chrono>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/nn/facetune_gan.h"
#include "trainer/train_options.h"
#include "trainer/training_data.h"

namespace facetune::trainer {

// Mean losses of the last logged window.
struct LossReport {
  int64_t step = 0;
  double d_loss = 0, r1 = 0;
  double rec = 0, cyc = 0, srec = 0, adv = 0, feat = 0, lap = 0, g_loss = 0;
  double pair = 0;  // mm; 0 when the pair weight is 0
  double samples_per_second = 0;
};

// The losses summed over the steps of one logging window. A checkpoint keeps
// the unfinished window, so that a run resumed between two logged steps logs
// the same means as one that was never stopped.
class LossWindow {
 public:
  void Add(const LossReport& r);
  // The window's mean losses at `step` and its samples per second (since the
  // window began, or since it was restored).
  LossReport Mean(int64_t step, int64_t batch) const;
  // The sums and the step count as a float64 tensor, and back.
  torch::Tensor ToTensor() const;
  static absl::StatusOr<LossWindow> FromTensor(const torch::Tensor& t);

 private:
  LossReport sum_;
  int64_t steps_ = 0;
  std::chrono::steady_clock::time_point start_ =
      std::chrono::steady_clock::now();
};

class Trainer {
 public:
  static absl::StatusOr<std::unique_ptr<Trainer>> Create(TrainingData data,
                                                         TrainOptions options);

  // One D update and one G update on a fresh unpaired batch.
  LossReport Step();
  // Runs to options.steps (from the current step), logging, evaluating with
  // `evaluate` (may be empty) and checkpointing. `progress` receives each
  // logged report and a one-line summary.
  using ProgressFn = std::function<void(const LossReport&, const std::string&)>;
  using EvalFn = std::function<absl::StatusOr<double>(Trainer&)>;
  absl::Status Run(const ProgressFn& progress, const EvalFn& evaluate);

  // Checkpoint: G, D, both optimizers, the step, the batch sampler's and
  // libtorch's random state and the unfinished logging window, so that a
  // resumed run continues the same loss curve; written atomically with a
  // checksummed trailer (trainer/run_files.h). LoadCheckpoint: NotFound
  // without a file, DataLoss for a truncated or damaged one, InvalidArgument
  // for one of another architecture.
  absl::Status SaveCheckpoint(const std::string& path);
  absl::Status LoadCheckpoint(const std::string& path);

  Generator& generator() { return g_; }
  const TrainingData& data() const { return data_; }
  int64_t step() const { return step_; }
  const TrainOptions& options() const { return options_; }
  // Mean style code per class over the training samples, [classes][style].
  std::vector<std::vector<float>> ClassStyles(int64_t max_per_class = 64);

 private:
  struct Batch;  // one step's content and style samples
  Trainer(TrainingData data, TrainOptions options);
  torch::Tensor Normalize(const torch::Tensor& mm) const;
  torch::Tensor Denormalize(const torch::Tensor& n) const;
  void ScheduleLearningRate();
  Batch SampleBatch();
  // The discriminator's update on `batch`: its loss and R1 penalty.
  std::pair<torch::Tensor, torch::Tensor> UpdateDiscriminator(
      const Batch& batch);
  // The generator's update on `batch`: fills the generator's terms of
  // `report`.
  void UpdateGenerator(const Batch& batch, LossReport* report);

  TrainingData data_;
  TrainOptions options_;
  Generator g_{nullptr};
  Discriminator d_{nullptr};
  std::unique_ptr<torch::optim::Adam> opt_g_, opt_d_;
  torch::Tensor pair_class_weight_;  // [classes] float32, PairClassWeights()
  int64_t step_ = 0;
  std::mt19937_64 rng_;
  LossWindow window_;  // the steps since the last logged one
};

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_TRAINING_H_
