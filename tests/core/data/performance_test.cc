#include "core/data/performance.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/data/arkit_names.h"
#include "gtest/gtest.h"

namespace facetune {
namespace {

TEST(PerformanceTest, SmoothWeightsOfArkitsShapesThatIctHas) {
  PerformanceOptions o;
  o.seconds = 4;
  o.fps = 30;
  const Performance p = DrawPerformance(o);
  ASSERT_EQ(p.weights.size(), 120u);
  ASSERT_EQ(p.names.size(), 51u);
  EXPECT_EQ(std::count(p.names.begin(), p.names.end(), "tongueOut"), 0);
  double largest_step = 0, total = 0;
  for (size_t f = 0; f < p.weights.size(); ++f) {
    ASSERT_EQ(p.weights[f].size(), 51u);
    for (size_t k = 0; k < 51; ++k) {
      const float w = p.weights[f][k];
      EXPECT_GE(w, 0.0f);
      EXPECT_LE(w, 1.0f);
      total += w;
      if (f > 0) {
        largest_step =
            std::max<double>(largest_step, std::abs(w - p.weights[f - 1][k]));
      }
    }
  }
  EXPECT_GT(total, 10.0);  // something happens
  // A bump of peak 1 over >= 0.3 s rises at most pi / (0.3 s) per second.
  EXPECT_LT(largest_step, 3.1416 / 0.3 / 30 + 1e-3);
  const Performance again = DrawPerformance(o);
  EXPECT_EQ(again.weights, p.weights);
  o.seed = 2;
  EXPECT_NE(DrawPerformance(o).weights, p.weights);
}

TEST(PerformanceTest, IctWeightsTakeTheirArkitShapesWeight) {
  const std::vector<std::string> arkit = {"browInnerUp", "eyeBlinkLeft"};
  const std::vector<float> w = {0.25f, 0.75f};
  const std::vector<std::string> ict = {"browInnerUp_L", "eyeBlink_L",
                                        "browInnerUp_R", "eyeBlink_R"};
  EXPECT_EQ(IctWeightsOfArkit(arkit, w, ict),
            (std::vector<float>{0.25f, 0.75f, 0.25f, 0.0f}));
}

}  // namespace
}  // namespace facetune
