// The linear path's initial bases (GeneratorOptions::linear_path): PCA of
// the training identities and an expression basis of their offsets.
#ifndef FACETUNE_TRAINER_LINEAR_BASES_H_
#define FACETUNE_TRAINER_LINEAR_BASES_H_

#include <torch/types.h>

#include <utility>

#include "trainer/train_options.h"
#include "trainer/training_data.h"

namespace facetune::trainer {

// Principal modes (directions times their sd) in normalized coordinates,
// [k, V * 3] each: of the training identities (k <= content_dim), and of
// the expression offsets from each subject's neutral (k <= style_dim; the
// classes' mean offsets first with options.class_expression_basis).
std::pair<torch::Tensor, torch::Tensor> LinearBases(
    const TrainingData& data, const TrainOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_LINEAR_BASES_H_
