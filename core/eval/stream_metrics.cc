#include "core/eval/stream_metrics.h"

#include <cmath>

#include "core/eval/metrics.h"

namespace facetune {

void SequenceMeter::Add(const Positions& out, const Positions& truth) {
  error_sum_ += Avd(out, truth);
  if (frames_ >= 2) {
    const Positions d2 =
        (out - 2 * out_[0] + out_[1]) - (truth - 2 * truth_[0] + truth_[1]);
    jitter_sum_ += d2.rowwise().norm().mean();
    ++jitter_frames_;
  }
  out_[1] = std::move(out_[0]);
  truth_[1] = std::move(truth_[0]);
  out_[0] = out;
  truth_[0] = truth;
  ++frames_;
}

double SequenceMeter::mean_error_mm() const {
  return frames_ > 0 ? error_sum_ / frames_ : std::nan("");
}

double SequenceMeter::jitter_mm() const {
  return jitter_frames_ > 0 ? jitter_sum_ / jitter_frames_ : std::nan("");
}

void SequenceMeter::Merge(const SequenceMeter& other) {
  frames_ += other.frames_;
  error_sum_ += other.error_sum_;
  jitter_frames_ += other.jitter_frames_;
  jitter_sum_ += other.jitter_sum_;
}

}  // namespace facetune
