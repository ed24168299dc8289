#include "core/model/one_euro_filter.h"

#include <cmath>

namespace facetune {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The smoothing factor of a first-order low-pass at `cutoff_hz` for a step
// of `dt` seconds.
double Alpha(double cutoff_hz, double dt) {
  const double tau = 1.0 / (2.0 * kPi * cutoff_hz);
  return 1.0 / (1.0 + tau / dt);
}

}  // namespace

std::vector<float> OneEuroFilter::Filter(absl::Span<const float> x,
                                         double t_seconds) {
  if (!started_ || x.size() != x_.size()) {
    started_ = true;
    t_ = t_seconds;
    x_.assign(x.begin(), x.end());
    dx_.assign(x.size(), 0.0f);
    return x_;
  }
  const double dt = t_seconds - t_;
  t_ = t_seconds;
  if (!(dt > 0)) return x_;
  const double a_d = Alpha(options_.d_cutoff_hz, dt);
  for (size_t i = 0; i < x.size(); ++i) {
    const double speed = (x[i] - x_[i]) / dt;
    const double dx = a_d * speed + (1 - a_d) * dx_[i];
    const double cutoff = options_.min_cutoff_hz + options_.beta * std::abs(dx);
    const double a = Alpha(cutoff, dt);
    dx_[i] = static_cast<float>(dx);
    x_[i] = static_cast<float>(a * x[i] + (1 - a) * x_[i]);
  }
  return x_;
}

}  // namespace facetune
