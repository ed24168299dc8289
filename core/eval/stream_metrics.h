// Metrics of a retargeted performance against its ground truth, frame by
// frame (`facetune-train eval-stream`, docs/evaluation.md "Streams").
//
//   error:  per frame, the mean over vertices of |out_v - truth_v| (mm, the
//           per-frame E_transfer), averaged over frames;
//   jitter: the mean over frames t (with two frames before it) and vertices
//           of |D2 out_v(t) - D2 truth_v(t)|, D2 x(t) = x(t) - 2 x(t-1) +
//           x(t-2) (mm per frame^2): temporal noise the truth does not have
//           (a smooth performance's own second difference cancels).
#ifndef FACETUNE_CORE_EVAL_STREAM_METRICS_H_
#define FACETUNE_CORE_EVAL_STREAM_METRICS_H_

#include <cstdint>

#include "core/mesh/mesh.h"

namespace facetune {

// Accumulates one sequence; frames in time order, all [V, 3] mm.
class SequenceMeter {
 public:
  void Add(const Positions& out, const Positions& truth);
  int64_t frames() const { return frames_; }
  double mean_error_mm() const;  // NaN before the first frame
  double jitter_mm() const;      // NaN before the third frame
  // Sums of another sequence's (to pool sequences frame-weighted).
  void Merge(const SequenceMeter& other);

 private:
  Positions out_[2], truth_[2];  // t - 1, t - 2
  int64_t frames_ = 0;
  double error_sum_ = 0;
  int64_t jitter_frames_ = 0;
  double jitter_sum_ = 0;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_EVAL_STREAM_METRICS_H_
