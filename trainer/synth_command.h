// `facetune-train synth`: generates the ict-coupled benchmark and measures,
// on its held-out split, offset copy's transfer error against the error floor
// due to per-subject style (intensity, asymmetry) alone.
#ifndef FACETUNE_TRAINER_SYNTH_COMMAND_H_
#define FACETUNE_TRAINER_SYNTH_COMMAND_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "core/data/ict_synth.h"
#include "core/eval/metrics.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct SynthCommandOptions {
  std::string ict_dir;  // ../shared/data/ict-face
  std::string out_dir;  // dataset root (FaceScape layout)
  SynthOptions synth;
  std::string law = "ict-coupled";  // sets synth.law (ParseCouplingLaw)
  // Sets synth.expressions (ParseExpressionSet).
  std::string expressions = "facescape";
  SplitOptions split;         // held-out subjects for the measurement
  std::string contact_sheet;  // PNG path; empty: none
};

// Generates, measures, writes <out>/benchmark.json, prints a summary.
absl::Status RunSynth(const SynthCommandOptions& options);

// The error floor: for each triplet (c, c', s), the distance between the
// ground truth x_{c,s} and the same expression on c's face with c''s
// per-subject style (what a perfect transfer of c''s expression yields).
// On a noisy set (noise_mm > 0) the ground truth is the noisy mesh, so the
// floor includes the ground truth's own noise, which no method can know.
ErrorSummary MeasureStyleFloor(const IctSynth& synth, const Dataset& dataset,
                               const std::vector<Triplet>& triplets);

// The noise alone: for each triplet, the distance between the clean ground
// truth x_{c,s} and the noisy one in `dataset` (0 on a clean set).
ErrorSummary MeasureNoiseFloor(const IctSynth& synth, const Dataset& dataset,
                               const std::vector<Triplet>& triplets);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_SYNTH_COMMAND_H_
