// Synthetic facial performances: smooth, overlapping ARKit blendshape weight
// curves over time, the input a live retargeting benchmark streams
// (`facetune-train synth-sequence`, `facetune-train eval-stream`,
// docs/benchmarks.md).
//
// Each event raises one of ARKit's 51 shapes that ICT-FaceKit has (every
// name but tongueOut) with a raised-cosine bump: it starts at a uniform
// time, lasts a uniform duration, peaks at a uniform weight; events overlap
// freely, and each shape's weight is the sum of its bumps clipped to
// [0, 1]. A second-order smooth curve (C1), as tracked faces are. A
// performance applies to ICT's 53 shapes through IctWeightsOfArkit
// (browInnerUp and cheekPuff drive both halves), so the same weights drive
// the generator's ground truth and an ARKit rig.
#ifndef FACETUNE_CORE_DATA_PERFORMANCE_H_
#define FACETUNE_CORE_DATA_PERFORMANCE_H_

#include <cstdint>
#include <string>
#include <vector>

namespace facetune {

struct PerformanceOptions {
  double seconds = 10.0;
  double fps = 60.0;
  uint64_t seed = 1;
  double events_per_second = 4.0;  // over all shapes
  double min_event_seconds = 0.3;
  double max_event_seconds = 1.5;
  double min_peak = 0.3;
  double max_peak = 1.0;
};

struct Performance {
  double fps = 60.0;
  // ARKit's names without tongueOut, in ArkitBlendshapeNames() order (51).
  std::vector<std::string> names;
  std::vector<std::vector<float>> weights;  // [frames][names] in [0, 1]
};

// Deterministic in the options. frames = round(seconds * fps) >= 1.
Performance DrawPerformance(const PerformanceOptions& options);

// ICT weights [blendshape_names.size()] of one frame's ARKit weights: each
// ICT shape takes the weight of the ARKit shape it is (part of),
// ArkitNameOfIct; names ARKit lacks get 0.
std::vector<float> IctWeightsOfArkit(
    const std::vector<std::string>& arkit_names,
    const std::vector<float>& arkit_weights,
    const std::vector<std::string>& ict_blendshape_names);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_PERFORMANCE_H_
