// `facetune-train eval`: scores a model bundle on any dataset of its topology
// with the paper's protocol, next to offset copy (and deformation transfer)
// and the class-mean neutralizer; writes report.md, report.json and
// error_maps.png. Expressions the bundle's training held out (its training
// config's "unseen_expressions") are summarized separately. It scores the
// test (or validation) part of the split the bundle stores on the dataset it
// was trained on, and refuses to score its training subjects there
// (trainer/eval_split.h); another dataset's own split otherwise.
#ifndef FACETUNE_TRAINER_EVAL_COMMAND_H_
#define FACETUNE_TRAINER_EVAL_COMMAND_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct EvalCommandOptions {
  std::string model_path;  // model.ftb
  std::string data_dir;    // FaceScape layout
  std::string report_dir;
  SplitOptions split;                 // as train / eval-baselines
  SplitPart part = SplitPart::kTest;  // --split test|val
  // Which of split's fractions and seed the command line gave; the others
  // are the bundle's stored ones (ResolveEvalSplit).
  bool test_fraction_given = false;
  bool val_fraction_given = false;
  bool split_seed_given = false;
  int threads = 2;
  int error_map_rows = 4;
  bool deformation_transfer = true;  // also score deformation transfer (slower)
  // The support threshold (mm, StyleFromChange::support_mm) for the "relative,
  // with the source's support" column; 0 leaves the column out.
  float support_mm = 0.2f;
  std::string command_line;
};

absl::Status RunEval(const EvalCommandOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_COMMAND_H_
