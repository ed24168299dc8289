#include "core/model/weight_precision.h"

#include <string>

#include "core/model/face_model.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"

namespace facetune {
namespace {

// The test bundle's tensors are small: round every one of 1,000 elements.
constexpr int64_t kSmall = 1000;

TEST(WeightPrecisionTest, HalfWeightsAreSmallerAndTransferAlike) {
  const testing::TestModel& t = testing::IctTestModel();
  auto half = WithHalfPrecisionWeights(t.contents, kSmall);
  ASSERT_TRUE(half.ok()) << half.status();
  EXPECT_FALSE(half->float16_tensors.empty());
  EXPECT_LT(half->generator_weights.size(),
            t.contents.generator_weights.size() * 0.8);
  auto bytes = SerializeBundle(*half);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(static_cast<uint8_t>((*bytes)[8]), kBundleFormatVersionHalfWeights);
  auto parsed = ParseBundle(*bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->float16_tensors, half->float16_tensors);
  auto a = FaceModel::Create(t.contents);
  auto b = FaceModel::Create(*parsed);
  ASSERT_TRUE(a.ok() && b.ok()) << b.status();
  const TransferRequest request{{t.faces[0], t.faces[1]},
                                StyleFromMesh{t.faces[5]}};
  auto out_a = (*a)->Transfer(request);
  auto out_b = (*b)->Transfer(request);
  ASSERT_TRUE(out_a.ok() && out_b.ok()) << out_b.status();
  double change = 0;
  for (size_t i = 0; i < out_a->faces.size(); ++i) {
    change =
        std::max(change, MaxVertexDistance(out_a->faces[i], out_b->faces[i]));
  }
  EXPECT_GT(change, 0.0);   // the weights did change
  EXPECT_LT(change, 0.05);  // mm; untrained weights, float16's 11 bits
}

TEST(WeightPrecisionTest, AFloat32BundleWithHalfTensorsIsRefused) {
  auto half =
      WithHalfPrecisionWeights(testing::IctTestModel().contents, kSmall);
  ASSERT_TRUE(half.ok());
  half->float16_tensors.clear();
  auto m = FaceModel::Create(*half);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("another precision"), std::string::npos)
      << m.status();
}

TEST(WeightPrecisionTest, CompactingTwiceChangesNothing) {
  auto once =
      WithHalfPrecisionWeights(testing::IctTestModel().contents, kSmall);
  ASSERT_TRUE(once.ok());
  auto twice = WithHalfPrecisionWeights(*once, kSmall);
  ASSERT_TRUE(twice.ok()) << twice.status();
  EXPECT_EQ(twice->float16_tensors, once->float16_tensors);
  EXPECT_TRUE(FaceModel::Create(*twice).ok());
}

}  // namespace
}  // namespace facetune
