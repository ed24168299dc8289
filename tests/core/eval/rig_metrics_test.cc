#include "core/eval/rig_metrics.h"

#include <set>

#include "gtest/gtest.h"

namespace facetune {
namespace {

TEST(RigMetricsTest, SupportIsWhereTheShapeMoves) {
  Positions still = Positions::Zero(4, 3);
  Positions moved = still;
  moved(1, 0) = 0.05f;  // below the threshold
  moved(2, 1) = 0.2f;
  moved(3, 2) = -1.0f;
  EXPECT_EQ(SupportOf(moved, still), (std::vector<int>{2, 3}));
  EXPECT_EQ(SupportOf(moved, still, 0.01f), (std::vector<int>{1, 2, 3}));
  // The error on the support, not diluted by the still vertices.
  Positions guess = moved;
  guess(3, 2) = 0.0f;
  EXPECT_DOUBLE_EQ(MeanDistanceOn(guess, moved, SupportOf(moved, still)), 0.5);
  EXPECT_DOUBLE_EQ(MeanDistanceOn(guess, moved, {}), 0.0);
}

TEST(RigMetricsTest, WeightsDriveTheRigLinearly) {
  const Positions rest = Positions::Constant(2, 3, 1.0f);
  std::vector<Positions> shapes = {rest, rest};
  shapes[0](0, 0) += 2.0f;
  shapes[1](1, 1) += 4.0f;
  const Positions base = Positions::Zero(2, 3);  // another neutral
  const Positions out =
      ApplyRigWeights(base, rest, shapes, {{0, 0.5f}, {1, 0.25f}});
  EXPECT_FLOAT_EQ(out(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(out(1, 1), 1.0f);
  EXPECT_FLOAT_EQ(out(1, 0), 0.0f);
}

TEST(RigMetricsTest, CombinationsAreSparseDistinctAndDeterministic) {
  const auto a = DrawWeightCombinations(200, 53, 6, 11);
  const auto b = DrawWeightCombinations(200, 53, 6, 11);
  ASSERT_EQ(a.size(), 200u);
  std::set<size_t> sizes;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_GE(a[i].weights.size(), 1u);
    ASSERT_LE(a[i].weights.size(), 6u);
    sizes.insert(a[i].weights.size());
    std::set<int> shapes;
    for (const auto& [k, w] : a[i].weights) {
      EXPECT_TRUE(k >= 0 && k < 53);
      EXPECT_TRUE(w >= 0.0f && w <= 1.0f);
      shapes.insert(k);
    }
    EXPECT_EQ(shapes.size(), a[i].weights.size());
    EXPECT_EQ(a[i].weights, b[i].weights);
  }
  EXPECT_EQ(sizes.size(), 6u);  // every count from 1 to 6 occurs
  EXPECT_NE(DrawWeightCombinations(1, 53, 6, 12)[0].weights, a[0].weights);
}

}  // namespace
}  // namespace facetune
