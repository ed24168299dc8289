#include "core/eval/stream_metrics.h"

#include <cmath>

#include "gtest/gtest.h"

namespace facetune {
namespace {

Positions Face(float x) {
  Positions p = Positions::Zero(4, 3);
  p.col(0).setConstant(x);
  return p;
}

TEST(SequenceMeterTest, ErrorPerFrameAndJitterBeyondTheTruthsMotion) {
  SequenceMeter m;
  EXPECT_TRUE(std::isnan(m.mean_error_mm()));
  // Truth moves at a constant speed; the output follows 0.5 mm off, then
  // wobbles by +-0.1 mm.
  for (int t = 0; t < 3; ++t) m.Add(Face(t + 0.5f), Face(t));
  EXPECT_NEAR(m.mean_error_mm(), 0.5, 1e-6);
  EXPECT_NEAR(m.jitter_mm(), 0.0, 1e-6);  // a steady offset is no jitter
  SequenceMeter w;
  for (int t = 0; t < 4; ++t) {
    w.Add(Face(t + (t % 2 == 0 ? 0.1f : -0.1f)), Face(t));
  }
  // D2 of +-0.1 alternating: 0.4 per frame.
  EXPECT_NEAR(w.jitter_mm(), 0.4, 1e-5);
  m.Merge(w);
  EXPECT_EQ(m.frames(), 7);
  EXPECT_NEAR(m.jitter_mm(), (0.0 + 0.4 + 0.4) / 3, 1e-5);
}

}  // namespace
}  // namespace facetune
