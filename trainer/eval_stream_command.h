// `facetune-train eval-stream`: scores live retargeting (the Retarget
// stream's computation, core/model/retarget_session.h) on synthetic
// performances of held-out subjects (trainer/performance_frames.h): per-frame
// error and temporal jitter (core/eval/stream_metrics.h) of mesh frames,
// clean and with scan noise, with smoothing off and at each smoothing
// setting, against per-frame offset copy; and of weight frames against ICT's
// own shapes offset-copied. Writes report.json and report.md
// (docs/evaluation.md "Streams").
#ifndef FACETUNE_TRAINER_EVAL_STREAM_COMMAND_H_
#define FACETUNE_TRAINER_EVAL_STREAM_COMMAND_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/data/performance.h"
#include "core/model/one_euro_filter.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct EvalStreamOptions {
  std::string model_path;  // a bundle with a stored split
  std::string data_dir;    // the dataset it was trained on (metadata.json)
  std::string ict_dir;     // ICT-FaceKit (../shared/data/ict-face)
  std::string report_dir;  // created if missing
  SplitPart part = SplitPart::kTest;
  int avatars = 4;  // held-out subjects after the performer
  PerformanceOptions performance;
  double noise_mm = 0.1;  // the noisy sequences' scan noise
  // Smoothing settings scored (besides off); empty: the defaults only.
  std::vector<OneEuroOptions> smoothing;
  int threads = 2;
  // Also write the sequences (trainer/performance_frames.h WriteSequences)
  // here, meshes as `sequence_format` files; empty: not written.
  std::string sequences_dir;
  std::string sequence_format = "drc";
  std::string command_line;  // recorded in the report
};

absl::Status RunEvalStream(const EvalStreamOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_STREAM_COMMAND_H_
