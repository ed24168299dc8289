#include "core/eval/rig_metrics.h"

#include <algorithm>
#include <numeric>
#include <random>

namespace facetune {

std::vector<int> SupportOf(const Positions& moved, const Positions& still,
                           float threshold_mm) {
  const Eigen::ArrayXf d = (moved - still).rowwise().norm().array();
  std::vector<int> out;
  for (int v = 0; v < static_cast<int>(d.size()); ++v) {
    if (d[v] > threshold_mm) out.push_back(v);
  }
  return out;
}

double MeanDistanceOn(const Positions& a, const Positions& b,
                      const std::vector<int>& vertices) {
  if (vertices.empty()) return 0.0;
  double sum = 0;
  for (int v : vertices) sum += (a.row(v) - b.row(v)).norm();
  return sum / static_cast<double>(vertices.size());
}

Positions ApplyRigWeights(const Positions& base, const Positions& rest,
                          const std::vector<Positions>& shapes,
                          const std::vector<std::pair<int, float>>& weights) {
  Positions out = base;
  for (const auto& [k, w] : weights) out += w * (shapes[k] - rest);
  return out;
}

std::vector<WeightCombination> DrawWeightCombinations(int count, int shapes,
                                                      int max_active,
                                                      uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> active(1, std::max(1, max_active));
  std::uniform_real_distribution<float> weight(0.0f, 1.0f);
  std::vector<int> order(static_cast<size_t>(shapes));
  std::vector<WeightCombination> out;
  for (int i = 0; i < count; ++i) {
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    const int n = std::min(active(rng), shapes);
    WeightCombination c;
    for (int j = 0; j < n; ++j) c.weights.emplace_back(order[j], weight(rng));
    std::sort(c.weights.begin(), c.weights.end());
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace facetune
