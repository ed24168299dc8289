#include "core/eval/metrics.h"

#include "core/eval/report.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

Positions Points(std::initializer_list<float> xyz) {
  Positions p(static_cast<int64_t>(xyz.size() / 3), 3);
  int i = 0;
  for (float v : xyz) p(i / 3, i % 3) = v, ++i;
  return p;
}

// 4 subjects x 3 classes on 2 vertices. Subject s is translated by (s, 0, 0);
// class e adds the offset e * (0, 1, 0) scaled by (1 + s * scale).
Dataset Toy(float scale) {
  Dataset ds;
  ds.topology.positions = Points({0, 0, 0, 1, 0, 0});
  ds.subjects = {"a", "b", "c", "d"};
  ds.expressions = {"neutral", "up", "upper"};
  for (int s = 0; s < 4; ++s) {
    for (int e = 0; e < 3; ++e) {
      FaceSample x;
      x.subject = s;
      x.expression = e;
      x.positions = ds.topology.positions;
      x.positions.col(0).array() += static_cast<float>(s);
      x.positions.col(1).array() += e * (1 + s * scale);
      ds.samples.push_back(x);
    }
  }
  return ds;
}

TEST(MetricsTest, AvdIsTheMeanVertexDistance) {
  const Positions a = Points({0, 0, 0, 0, 0, 0});
  const Positions b = Points({3, 4, 0, 0, 0, 1});
  EXPECT_DOUBLE_EQ(Avd(a, b), 3.0);
  EXPECT_EQ(VertexDistances(a, b), (std::vector<float>{5, 1}));
}

TEST(MetricsTest, TripletsAreDeterministicAndValid) {
  const Dataset ds = Toy(0);
  TripletOptions opt;
  opt.per_expression = 7;
  const auto t = SampleTriplets(ds, {0, 1, 2, 3}, opt);
  ASSERT_EQ(t.size(), 14u);
  for (const Triplet& x : t) {
    EXPECT_NE(x.content_subject, x.style_subject);
    EXPECT_NE(x.expression, 0);
  }
  const auto again = SampleTriplets(ds, {0, 1, 2, 3}, opt);
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(t[i].content_subject, again[i].content_subject);
    EXPECT_EQ(t[i].style_subject, again[i].style_subject);
  }
  EXPECT_TRUE(SampleTriplets(ds, {2}, opt).empty());  // needs two subjects
}

TEST(MetricsTest, OffsetCopyIsExactOnlyWhenOffsetsAreShared) {
  const Dataset same = Toy(0);
  const auto t = SampleTriplets(same, {0, 1, 2, 3});
  auto s = EvaluateTransfer(same, t, OffsetCopy());
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->overall, 0.0, 1e-6);
  const Dataset scaled = Toy(0.5f);
  s = EvaluateTransfer(scaled, t, OffsetCopy());
  ASSERT_TRUE(s.ok());
  EXPECT_GT(s->overall, 0.1);
  // The error is e * 0.5 * |c - c'| on the y axis: check one class exactly.
  double expected = 0;
  int n = 0;
  for (const Triplet& x : t) {
    if (x.expression != 1) continue;
    expected += 0.5 * std::abs(x.content_subject - x.style_subject);
    ++n;
  }
  EXPECT_NEAR(s->per_expression.at(1), expected / n, 1e-5);
  EXPECT_EQ(s->count.at(1), 50);
}

TEST(MetricsTest, TransferShapeMismatchIsAnError) {
  const Dataset ds = Toy(0);
  TransferFn bad = [](const TransferInputs&) -> absl::StatusOr<Positions> {
    return Points({0, 0, 0});
  };
  auto s = EvaluateTransfer(ds, SampleTriplets(ds, {0, 1}), bad);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MetricsTest, NeutralizationAndIdentityDecomposition) {
  const Dataset ds = Toy(0);
  auto neu = ClassMeanOffsetNeutralizer(ds, {0, 1});
  ASSERT_TRUE(neu.ok());
  auto e_neu = EvaluateNeutralization(ds, {2, 3}, *neu);
  ASSERT_TRUE(e_neu.ok());
  EXPECT_NEAR(e_neu->overall, 0.0, 1e-6);  // shared offsets: exact
  auto e_id = EvaluateIdentityDecomposition(ds, {2, 3}, *neu);
  ASSERT_TRUE(e_id.ok());
  EXPECT_NEAR(*e_id, 0.0, 1e-6);
  // The identity map keeps expressions: per vertex the y values are
  // {0, 1, 2} (scale 0) around mean 1, population sd sqrt(2/3).
  MeshFn identity = [](const FaceSample& x) -> absl::StatusOr<Positions> {
    return x.positions;
  };
  e_id = EvaluateIdentityDecomposition(ds, {2, 3}, identity);
  ASSERT_TRUE(e_id.ok());
  EXPECT_NEAR(*e_id, std::sqrt(2.0 / 3.0), 1e-6);
  e_neu = EvaluateNeutralization(ds, {2, 3}, identity);
  EXPECT_NEAR(e_neu->per_expression.at(2), 2.0, 1e-6);
}

TEST(MetricsTest, ClassMeanOffsetTransferAddsTheTrainingMeanOffset) {
  // Scale 0.5: class e of subject s moves e * (1 + s / 2) in y. Trained on
  // subjects 0 and 1, the mean offset of class e is e * 1.25.
  const Dataset ds = Toy(0.5f);
  absl::StatusOr<TransferFn> fn = ClassMeanOffsetTransfer(ds, {0, 1});
  ASSERT_TRUE(fn.ok()) << fn.status();
  const Positions& neutral_c = ds.samples[ds.Find(2, 0)].positions;
  const Positions& face = ds.samples[ds.Find(3, 2)].positions;
  const Positions& neutral_s = ds.samples[ds.Find(3, 0)].positions;
  absl::StatusOr<Positions> y = (*fn)({&neutral_c, &face, &neutral_s, 2, 2});
  ASSERT_TRUE(y.ok());
  EXPECT_NEAR((*y - neutral_c).col(1).maxCoeff(), 2 * 1.25, 1e-6);
  EXPECT_NEAR((*y - neutral_c).col(1).minCoeff(), 2 * 1.25, 1e-6);
  EXPECT_NEAR((*y - neutral_c).col(0).cwiseAbs().maxCoeff(), 0.0, 1e-6);
  // The source face plays no part; the class does.
  y = (*fn)({&neutral_c, &neutral_c, &neutral_c, 2, 1});
  ASSERT_TRUE(y.ok());
  EXPECT_NEAR((*y - neutral_c).col(1).maxCoeff(), 1.25, 1e-6);
  // Without the class it refuses.
  EXPECT_EQ((*fn)({&neutral_c, &face, &neutral_s, 2, -1}).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Subject 2's truth is 2 * 2 = 4: the error is the per-subject intensity
  // no class mean knows.
  const auto t = SampleTriplets(ds, {2, 3});
  absl::StatusOr<ErrorSummary> e = EvaluateTransfer(ds, t, *fn);
  ASSERT_TRUE(e.ok());
  EXPECT_GT(e->overall, 0.5);
}

TEST(ReportTest, MarkdownTableInTheShapeOfTable4) {
  const Dataset ds = Toy(0.5f);
  const auto t = SampleTriplets(ds, {0, 1, 2, 3});
  MethodReport a;
  a.name = "offset copy";
  a.transfer = *EvaluateTransfer(ds, t, OffsetCopy());
  MethodReport b;
  b.name = "no transfer";  // returns the content neutral
  b.transfer = *EvaluateTransfer(
      ds, t, [](const TransferInputs& in) -> absl::StatusOr<Positions> {
        return *in.content_neutral;
      });
  ReportContext ctx;
  ctx.dataset = "toy";
  ctx.triplets = static_cast<int>(t.size());
  const std::string md = ReportMarkdown(ds.expressions, {a, b}, ctx);
  EXPECT_THAT(md, HasSubstr("| expression | offset copy | no transfer |"));
  EXPECT_THAT(md, HasSubstr("| up |"));
  EXPECT_THAT(md, HasSubstr("| **overall** |"));
  EXPECT_THAT(md, HasSubstr("offset copy / no transfer = "));
  const std::string json = ReportJson(ds.expressions, {a, b}, ctx);
  EXPECT_THAT(json, HasSubstr("\"e_transfer\""));
  EXPECT_THAT(json, HasSubstr("\"upper\""));
  EXPECT_THAT(md, HasSubstr("- held-out subjects: 0"));  // no split named
  EXPECT_THAT(json, Not(HasSubstr("\"split\"")));
}

TEST(ReportTest, SaysWhichSplitItScoredAndTheFingerprint) {
  const Dataset ds = Toy(0.5f);
  MethodReport a;
  a.name = "offset copy";
  a.transfer = *EvaluateTransfer(ds, SampleTriplets(ds, {0, 1}), OffsetCopy());
  ReportContext ctx;
  ctx.split = "validation";
  ctx.test_subjects = 2;
  ctx.triplets = 4;
  ctx.dataset_fingerprint = "0123456789abcdef";
  const std::string md = ReportMarkdown(ds.expressions, {a}, ctx);
  EXPECT_THAT(md, HasSubstr("- scored split: validation, 2 subjects; "
                            "transfer triplets: 4\n"));
  EXPECT_THAT(md, HasSubstr("- dataset fingerprint: `0123456789abcdef`\n"));
  EXPECT_THAT(md, Not(HasSubstr("held-out subjects")));
  const std::string json = ReportJson(ds.expressions, {a}, ctx);
  EXPECT_THAT(json, HasSubstr("\"split\": \"validation\""));
  EXPECT_THAT(json, HasSubstr("\"test_subjects\": 2"));
  EXPECT_THAT(json, HasSubstr("\"dataset_fingerprint\": \"0123456789abcdef\""));
}

}  // namespace
}  // namespace facetune
