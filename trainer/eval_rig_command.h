// `facetune-train eval-rig`: scores the rig a bundle generates for held-out
// faces against the ground truth of an ICT shape-set dataset (`synth
// --expressions ict`), each shape on its own support (the vertices its true
// shape moves by more than support_mm), next to what platforms do today
// (ICT's own shapes offset-copied onto the face) and deformation transfer
// of ICT's shapes; then random sparse weight combinations applied to each
// rig linearly, against the generator's ground truth for the same weights.
// Writes report.json and report.md (docs/evaluation.md "Rigs").
#ifndef FACETUNE_TRAINER_EVAL_RIG_COMMAND_H_
#define FACETUNE_TRAINER_EVAL_RIG_COMMAND_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "core/eval/rig_metrics.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct EvalRigOptions {
  std::string model_path;             // model.ftb trained on the ICT shape set
  std::string data_dir;               // the dataset with its metadata.json
  std::string ict_dir;                // ICT-FaceKit (../shared/data/ict-face)
  std::string report_dir;             // created if missing
  SplitPart part = SplitPart::kTest;  // of the bundle's stored split
  int combinations = 200;             // random sparse weight combinations
  int max_active = 6;                 // shapes per combination, at most
  uint64_t combination_seed = 11;
  double support_mm = kRigSupportMm;  // > 0
  int threads = 2;
  std::string command_line;  // recorded in the report
};

absl::Status RunEvalRig(const EvalRigOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_RIG_COMMAND_H_
