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

#include <functional>
#include <random>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/eval/metrics.h"
#include "core/nn/facetune_gan.h"

namespace facetune {

struct LossWeights {
  double rec = 1.0;        // reconstruction, AVD in mm (Eq. 5)
  double cyc = 1.0;        // cycle, AVD in mm (Eq. 6)
  double srec = 0.4;       // style reconstruction, L1 on codes (Eq. 7)
  double adv = 1.0;        // adversarial, target class output only (Eq. 8)
  double feat = 1.0;       // feature matching, L1 on D features (Eq. 9)
  double r1 = 10.0;        // R1 gradient penalty on real samples (Eq. 10)
  double laplacian = 1.0;  // uniform Laplacian of translated meshes, mm
  // What the Laplacian term smooths. false (the paper): the translated mesh
  // itself, which also pulls every translation towards a smoother face than
  // the truth. true: the translation's displacement from the content face
  // (G(c, s) - G(c, s_x) with residual translation, else G(c, s) - x), so
  // that only the change of expression is asked to be smooth.
  bool laplacian_of_change = false;
  // Our extension, 0 = the paper's unpaired objective: AVD in mm between the
  // translation G(x, s) and the content subject's own mesh of the style
  // sample's class, when the training set has it (FaceScape and ict-coupled
  // hold every subject in every expression; CoMA does not).
  double pair = 0.0;
  // Exponent p of the paired loss's class balance: the term of a sample whose
  // target class is k is weighted by (m_k / m)^-p, normalized to mean 1 over
  // the classes, where m_k is class k's mean AVD from the subject's neutral
  // over the training subjects (mm) and m the mean of m_k (the neutral class
  // counts as m). 0 = every sample alike; 1 = every class's error counted
  // relative to its size, so small expressions (eye closing) are not
  // drowned by large ones.
  double pair_class_balance = 0.0;
};

struct TrainOptions {
  GeneratorOptions generator;
  DiscriminatorOptions discriminator;  // num_classes set from the data
  LossWeights weights;
  int64_t batch = 8;
  int64_t steps = 1000;          // generator updates (one D update each)
  double lr = 1e-4;              // Adam
  // Cosine decay of the learning rate from lr to lr * lr_final_fraction over
  // the run; 1 keeps it constant (the paper).
  double lr_final_fraction = 1.0;
  // Linear warm-up of the learning rate over the first steps; 0: none.
  int64_t lr_warmup_steps = 0;
  double weight_decay = 5e-5;
  double beta1 = 0.5;            // GAN-customary; the paper does not say
  double beta2 = 0.999;
  uint64_t seed = 0;
  int64_t log_every = 10;        // steps between CSV rows / progress lines
  int64_t eval_every = 0;        // steps between held-out E_transfer; 0: end
  int64_t checkpoint_every = 0;  // steps between checkpoints; 0: end only
  std::string checkpoint_path;   // empty: none
  std::string csv_path;          // empty: none
  int eval_triplets = 5;         // per expression for periodic evaluation
  // The linear path's expression basis (GeneratorOptions::linear_path).
  // false: PCA of the offsets from each subject's neutral (global modes).
  // true: first the classes' mean offsets, each local to its expression,
  // then PCA of what they leave; needs each subject's neutral (else PCA).
  bool class_expression_basis = false;
};

// Mean losses of the last logged window.
struct LossReport {
  int64_t step = 0;
  double d_loss = 0, r1 = 0;
  double rec = 0, cyc = 0, srec = 0, adv = 0, feat = 0, lap = 0, g_loss = 0;
  double pair = 0;  // mm; 0 when the pair weight is 0
  double samples_per_second = 0;
};

// Presets sized for this 2-core machine (docs/training.md): "smoke" (CI,
// seconds), "quick", "default". Unknown name: InvalidArgument.
absl::StatusOr<TrainOptions> PresetOptions(const std::string& preset);

// The normalized training data and what the networks are built on.
struct TrainingData {
  std::shared_ptr<const NetTopology> topology;
  Mesh template_mesh;
  torch::Tensor positions;  // [N, V, 3] float32 mm, the training samples
  torch::Tensor labels;     // [N] int64 class indices
  torch::Tensor subjects;   // [N] int64, 0-based among the training subjects
  // [training subjects, classes] int64: the sample of each (subject, class),
  // -1 where the dataset has none.
  torch::Tensor pair_index;
  torch::Tensor mean, std;  // [V, 3] float32 mm
  std::shared_ptr<const CsrOperator> laplacian;  // (V, V)
  int64_t num_classes = 0;
};

// The samples of `train_subjects`, without those of `excluded_classes`
// (expressions held out of training to measure unseen-style transfer).
absl::StatusOr<TrainingData> MakeTrainingData(
    const Dataset& dataset, const std::vector<int>& train_subjects,
    std::shared_ptr<const NetTopology> topology,
    const std::vector<int>& excluded_classes = {});

// The paired loss's weight per target class for LossWeights::
// pair_class_balance = p: [classes] float32, mean 1, (m_k / m)^-p up to that
// normalization; all ones when p = 0 or no subject has a neutral.
torch::Tensor PairClassWeights(const TrainingData& data, double p);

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

  // Checkpoint: G, D, both optimizers, step; written atomically.
  absl::Status SaveCheckpoint(const std::string& path);
  absl::Status LoadCheckpoint(const std::string& path);

  // Transfer in mm for evaluation (no grad, eval mode restored after).
  TransferFn TransferFunction();

  Generator& generator() { return g_; }
  const TrainingData& data() const { return data_; }
  int64_t step() const { return step_; }
  const TrainOptions& options() const { return options_; }
  // Mean style code per class over the training samples, [classes][style].
  std::vector<std::vector<float>> ClassStyles(int64_t max_per_class = 64);

 private:
  Trainer(TrainingData data, TrainOptions options);
  torch::Tensor Normalize(const torch::Tensor& mm) const;
  // Principal modes (directions times their sd) in normalized coordinates,
  // [k, V * 3] each: of the training identities (k <= content_dim), and of
  // the expression offsets from each subject's neutral (k <= style_dim).
  std::pair<torch::Tensor, torch::Tensor> LinearBases() const;
  void ScheduleLearningRate();
  torch::Tensor Denormalize(const torch::Tensor& n) const;

  TrainingData data_;
  TrainOptions options_;
  Generator g_{nullptr};
  Discriminator d_{nullptr};
  std::unique_ptr<torch::optim::Adam> opt_g_, opt_d_;
  torch::Tensor pair_class_weight_;  // [classes] float32, PairClassWeights()
  int64_t step_ = 0;
  std::mt19937_64 rng_;
};

}  // namespace facetune

#endif  // FACETUNE_TRAINER_TRAINING_H_
