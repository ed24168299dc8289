// Scoring a blendshape rig against ground truth: each shape on its own
// support (the vertices the true shape moves), and random sparse weight
// combinations applied to the rig linearly, as rigs are used.
#ifndef FACETUNE_CORE_EVAL_RIG_METRICS_H_
#define FACETUNE_CORE_EVAL_RIG_METRICS_H_

#include <cstdint>
#include <utility>
#include <vector>

#include "core/mesh/mesh.h"

namespace facetune {

// The support threshold of the ARKit rig benchmark: a shape's support is
// the vertices its ground truth moves by more than this from the neutral.
inline constexpr float kRigSupportMm = 0.1f;

// The vertices where |moved - still| > threshold_mm (both [V, 3] mm),
// ascending.
std::vector<int> SupportOf(const Positions& moved, const Positions& still,
                           float threshold_mm = kRigSupportMm);

// The mean over `vertices` of |a_v - b_v| (mm); 0 for no vertices.
double MeanDistanceOn(const Positions& a, const Positions& b,
                      const std::vector<int>& vertices);

// A rig driven by weights: base + sum_k w_k (shapes[k] - rest), with rest
// the rig's own neutral (the base of its deltas) and `weights` pairs (shape
// index, weight). All [V, 3] mm.
Positions ApplyRigWeights(const Positions& base, const Positions& rest,
                          const std::vector<Positions>& shapes,
                          const std::vector<std::pair<int, float>>& weights);

// One random sparse combination of a rig's shapes: 1 to max_active distinct
// shapes (uniform count, uniform shapes), each weight uniform in [0, 1].
struct WeightCombination {
  std::vector<std::pair<int, float>> weights;  // (shape index, weight)
};
// `count` combinations over `shapes` shapes, deterministic in seed.
std::vector<WeightCombination> DrawWeightCombinations(int count, int shapes,
                                                      int max_active,
                                                      uint64_t seed);

}  // namespace facetune

#endif  // FACETUNE_CORE_EVAL_RIG_METRICS_H_
