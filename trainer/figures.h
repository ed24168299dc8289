// Pictures for reports: expression contact sheets and per-vertex error maps
// (as in the FaceTuneGAN paper's Figures 4, 5 and 7), rendered with
// core/render and written as PNG.
#ifndef FACETUNE_TRAINER_FIGURES_H_
#define FACETUNE_TRAINER_FIGURES_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/data/dataset.h"
#include "core/eval/metrics.h"

namespace facetune::trainer {

// One tile per expression of `subject`, coloured by each vertex's
// displacement from the subject's neutral (0 to `max_mm`), with a colour bar.
absl::Status WriteExpressionContactSheet(const Dataset& dataset, int subject,
                                         const std::string& path,
                                         float max_mm = 8.0f);

// A method's prediction for one triplet, to be drawn beside the ground truth.
struct NamedPrediction {
  std::string label;    // short, drawn under the tile with the AVD ("DT")
  Positions positions;  // [V, 3] float32 mm
};

// One row per triplet: content neutral, ground truth, then each method's
// prediction coloured by its per-vertex error against the ground truth
// (0 to `max_mm`), labelled with its AVD; a colour bar at the bottom.
absl::Status WriteErrorMaps(
    const Dataset& dataset, const std::vector<Triplet>& triplets,
    const std::vector<std::vector<NamedPrediction>>& predictions,
    const std::string& path, float max_mm = 4.0f);

// A transfer method drawn in error maps.
struct LabelledTransfer {
  std::string label;  // as NamedPrediction::label
  TransferFn transfer;
};

// WriteErrorMaps of up to `rows` of `triplets`, one every
// 4 * per_expression of them (the first triplets of a few distinct
// expressions), with each method's prediction.
absl::Status WriteTransferErrorMaps(
    const Dataset& dataset, const std::vector<Triplet>& triplets,
    int per_expression, int rows, const std::vector<LabelledTransfer>& methods,
    const std::string& path);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_FIGURES_H_
