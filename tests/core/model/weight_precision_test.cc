#include "core/model/weight_precision.h"

#include <cmath>
#include <string>

#include "core/model/face_model.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"

namespace facetune {
namespace {

// The test bundle's tensors are small: round every one of 1,000 elements.
constexpr int64_t kSmall = 1000;

// The largest vertex distance between two bundles' Transfer of two test
// faces to a third's style, mm (infinity when either fails).
double TransferChange(const BundleContents& x, const BundleContents& y) {
  const testing::TestModel& t = testing::IctTestModel();
  auto a = FaceModel::Create(x);
  auto b = FaceModel::Create(y);
  EXPECT_TRUE(a.ok() && b.ok()) << (a.ok() ? b.status() : a.status());
  if (!a.ok() || !b.ok()) return INFINITY;
  const TransferRequest request{{t.faces[0], t.faces[1]},
                                StyleFromMesh{t.faces[5]}};
  auto out_a = (*a)->Transfer(request);
  auto out_b = (*b)->Transfer(request);
  EXPECT_TRUE(out_a.ok() && out_b.ok()) << out_b.status();
  if (!out_a.ok() || !out_b.ok()) return INFINITY;
  double change = 0;
  for (size_t i = 0; i < out_a->faces.size(); ++i) {
    change =
        std::max(change, MaxVertexDistance(out_a->faces[i], out_b->faces[i]));
  }
  return change;
}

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
  const double change = TransferChange(t.contents, *parsed);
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

// Rounded float32 tensors stay float32 with their low 8 mantissa bits zero
// (15 of 23 kept), move the outputs far less than float16, and compress.
TEST(WeightPrecisionTest, RoundedFloat32TensorsMoveLittleAndCompress) {
  const testing::TestModel& t = testing::IctTestModel();
  auto names = Float16Candidates(t.contents, kSmall);
  ASSERT_TRUE(names.ok()) << names.status();
  auto rounded = WithRoundedFloat32Tensors(t.contents, *names, 15);
  ASSERT_TRUE(rounded.ok()) << rounded.status();
  EXPECT_TRUE(rounded->float16_tensors.empty());
  const double change = TransferChange(t.contents, *rounded);
  EXPECT_GT(change, 0.0);
  EXPECT_LT(change, 0.05 / 32);  // float16's bound, 5 bits finer
  BundleContents plain = t.contents;
  plain.compressed = true;
  rounded->compressed = true;
  EXPECT_LT(SerializeBundle(*rounded)->size(),
            SerializeBundle(plain)->size() * 0.9);
}

TEST(WeightPrecisionTest, RoundingRefusesBadNamesAndBits) {
  const BundleContents& c = testing::IctTestModel().contents;
  auto names = Float16Candidates(c, kSmall);
  ASSERT_TRUE(names.ok());
  EXPECT_EQ(WithRoundedFloat32Tensors(c, *names, 24).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WithRoundedFloat32Tensors(c, {"no.such"}, 15).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto half = WithFloat16Tensors(c, {names->front()});
  ASSERT_TRUE(half.ok());
  auto r = WithRoundedFloat32Tensors(*half, {names->front()}, 15);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("not a float32 tensor"),
            std::string::npos)
      << r.status();
  // The others of a compact bundle round, and it keeps its float16 tensors.
  auto mixed = WithRoundedFloat32Tensors(
      *half, std::vector<std::string>(names->begin() + 1, names->end()), 15);
  ASSERT_TRUE(mixed.ok()) << mixed.status();
  EXPECT_EQ(mixed->float16_tensors, half->float16_tensors);
  EXPECT_TRUE(FaceModel::Create(*mixed).ok());
}

}  // namespace
}  // namespace facetune
