// `facetune-train eval-baselines`: scores offset copy and deformation
// transfer (and the class-mean neutralizer, fitted on the training subjects)
// on a dataset's test (or validation) subjects with the paper's protocol,
// and writes report.json, report.md and error_maps.png.
#ifndef FACETUNE_TRAINER_EVAL_BASELINES_COMMAND_H_
#define FACETUNE_TRAINER_EVAL_BASELINES_COMMAND_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct EvalBaselinesOptions {
  std::string data_dir;               // FaceScape layout
  std::string report_dir;             // created if missing
  SplitOptions split;                 // same defaults as `synth`
  SplitPart part = SplitPart::kTest;  // --split test|val
  int threads = 2;
  int error_map_rows = 4;  // triplets drawn in error_maps.png
  bool deformation_transfer = true;
  std::string command_line;  // recorded in the report
};

absl::Status RunEvalBaselines(const EvalBaselinesOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_BASELINES_COMMAND_H_
