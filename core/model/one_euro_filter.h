// OneEuroFilter: the 1€ filter (Casiez, Roussel and Vogel, CHI 2012), the
// standard smoother of live tracking signals: a low-pass filter whose cutoff
// rises with the signal's speed, so that a face at rest stops jittering
// while a fast expression change keeps little lag.
//
// For each component x of a vector sampled at times t (seconds):
//   dx_hat = lowpass(dx/dt, d_cutoff_hz)
//   cutoff = min_cutoff_hz + beta * |dx_hat|
//   x_hat  = lowpass(x, cutoff)
// where lowpass(v, f) = a v + (1 - a) previous, a = 1 / (1 + 1/(2 pi f dt)).
// The first sample passes unchanged.
//
// Not thread-safe: one filter per signal (a Retarget stream has one).
#ifndef FACETUNE_CORE_MODEL_ONE_EURO_FILTER_H_
#define FACETUNE_CORE_MODEL_ONE_EURO_FILTER_H_

#include <vector>

#include "absl/types/span.h"

namespace facetune {

// The defaults were chosen for Retarget's style codes on the validation
// subjects (`facetune-train eval-stream --split val`, docs/results.md
// "Streams"): the lowest jitter on noisy sequences among the settings whose
// per-frame error rises by at most 5% on clean and on noisy ones.
struct OneEuroOptions {
  // Cutoff at rest, Hz (> 0): lower smooths more and lags more.
  float min_cutoff_hz = 3.0f;
  // How fast the cutoff rises with speed, per unit of the signal per second
  // (>= 0): higher lags less on fast motion and smooths it less.
  float beta = 1.0f;
  // Cutoff of the speed estimate, Hz (> 0).
  float d_cutoff_hz = 1.0f;
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(OneEuroOptions options) : options_(options) {}

  // The filtered `x` at `t_seconds`, which must be later than the previous
  // call's (the caller checks); the first call (or the first after Reset)
  // returns `x`. Every call must pass the same number of components.
  std::vector<float> Filter(absl::Span<const float> x, double t_seconds);
  // Forgets the history: the next sample passes unchanged.
  void Reset() { started_ = false; }

 private:
  OneEuroOptions options_;
  bool started_ = false;
  double t_ = 0;
  std::vector<float> x_;   // previous filtered value
  std::vector<float> dx_;  // previous filtered speed
};

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_ONE_EURO_FILTER_H_
