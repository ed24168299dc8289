// The training split as tensors: normalized positions' statistics, labels,
// each subject's sample of each class, and the Laplacian the losses use.
#ifndef FACETUNE_TRAINER_TRAINING_DATA_H_
#define FACETUNE_TRAINER_TRAINING_DATA_H_

#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/nn/csr_op.h"
#include "core/nn/facetune_gan.h"

namespace facetune::trainer {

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
  torch::Tensor mean, std;                       // [V, 3] float32 mm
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

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_TRAINING_DATA_H_
