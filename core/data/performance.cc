#include "core/data/performance.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/data/arkit_names.h"

namespace facetune {

Performance DrawPerformance(const PerformanceOptions& o) {
  Performance p;
  p.fps = o.fps;
  const std::vector<std::string>& without = ArkitNamesWithoutIctShape();
  for (const std::string& n : ArkitBlendshapeNames()) {
    if (std::find(without.begin(), without.end(), n) == without.end()) {
      p.names.push_back(n);
    }
  }
  const int frames =
      std::max(1, static_cast<int>(std::lround(o.seconds * o.fps)));
  p.weights.assign(frames, std::vector<float>(p.names.size(), 0.0f));
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<int> shape(
      0, static_cast<int>(p.names.size()) - 1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const int events = std::max(
      1, static_cast<int>(std::lround(o.events_per_second * o.seconds)));
  for (int e = 0; e < events; ++e) {
    const int k = shape(rng);
    const double length =
        o.min_event_seconds +
        unit(rng) * (o.max_event_seconds - o.min_event_seconds);
    const double start = unit(rng) * o.seconds - 0.5 * length;
    const double peak = o.min_peak + unit(rng) * (o.max_peak - o.min_peak);
    for (int f = 0; f < frames; ++f) {
      const double u = (f / o.fps - start) / length;  // [0, 1] inside
      if (u <= 0 || u >= 1) continue;
      p.weights[f][k] += static_cast<float>(
          peak * 0.5 * (1.0 - std::cos(2.0 * 3.14159265358979323846 * u)));
    }
  }
  for (auto& frame : p.weights) {
    for (float& w : frame) w = std::clamp(w, 0.0f, 1.0f);
  }
  return p;
}

std::vector<float> IctWeightsOfArkit(
    const std::vector<std::string>& arkit_names,
    const std::vector<float>& arkit_weights,
    const std::vector<std::string>& ict_blendshape_names) {
  std::vector<float> w(ict_blendshape_names.size(), 0.0f);
  for (size_t i = 0; i < ict_blendshape_names.size(); ++i) {
    const std::string a = ArkitNameOfIct(ict_blendshape_names[i]);
    const auto it = std::find(arkit_names.begin(), arkit_names.end(), a);
    if (it != arkit_names.end()) w[i] = arkit_weights[it - arkit_names.begin()];
  }
  return w;
}

}  // namespace facetune
