#include "core/data/ict_synth.h"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/eval/metrics.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

const IctSynth& Synth() {
  static const IctSynth* synth = [] {
    auto model = LoadIctModel(testing::IctDataDir());
    if (!model.ok()) std::abort();
    SynthOptions opt;
    opt.subjects = 4;
    auto s = IctSynth::Create(*std::move(model), opt);
    if (!s.ok()) std::abort();
    return new IctSynth(*std::move(s));
  }();
  return *synth;
}

TEST(IctModelTest, LoadsTheWholeModel) {
  const IctModel& m = Synth().model();
  EXPECT_EQ(m.neutral.num_vertices(), 6706);
  EXPECT_EQ(m.identity_modes.size(), 100u);
  EXPECT_EQ(m.blendshapes.size(), 53u);
  EXPECT_EQ(m.blendshape_names.front(), "browDown_L");
  EXPECT_EQ(m.landmarks.size(), 68u);
  // identity000 is 1 sd of the strongest mode: a visible offset.
  EXPECT_GT(m.identity_modes[0].rowwise().norm().maxCoeff(), 1.0f);
}

TEST(IctSynthTest, RecipesCoverFaceScapeInOrder) {
  const auto& r = Synth().recipes();
  ASSERT_EQ(r.size(), kFaceScapeExpressions.size());
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_EQ(r[i].name, std::string(kFaceScapeExpressions[i]));
    EXPECT_EQ(r[i].terms.empty(), i == 0) << r[i].name;
  }
}

TEST(IctSynthTest, DeterministicAndNeutralIsIdentity) {
  const IctSynth& s = Synth();
  const SubjectParams a = s.DrawSubject(3), b = s.DrawSubject(3);
  EXPECT_EQ(a.identity, b.identity);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_NE(s.DrawSubject(4).identity, a.identity);
  EXPECT_TRUE(s.Expression(a, a, 0).isApprox(s.Identity(a)));
  EXPECT_EQ(s.Expression(a, a, 5), s.Expression(b, b, 5));
}

TEST(IctSynthTest, EveryExpressionMovesTheFace) {
  const IctSynth& s = Synth();
  const SubjectParams a = s.DrawSubject(0);
  const Positions n = s.Identity(a);
  for (int e = 1; e < 20; ++e) {
    EXPECT_GT(Avd(s.Expression(a, a, e), n), 0.05) << s.recipes()[e].name;
  }
}

TEST(IctSynthTest, OffsetsDependOnMorphology) {
  // On the raw linear model offsets are the same for every face; here they
  // are not, and a jaw opening differs by more than the style alone explains.
  const IctSynth& s = Synth();
  const SubjectParams a = s.DrawSubject(0), b = s.DrawSubject(1);
  SubjectParams b_with_a_style = b;
  b_with_a_style.intensity = a.intensity;
  b_with_a_style.asymmetry = a.asymmetry;
  for (int e : {2, 16, 17}) {  // mouth_stretch, cheek_blowing, eye_closed
    const Positions da = s.Expression(a, a, e) - s.Identity(a);
    const Positions db = s.Expression(b, b_with_a_style, e) - s.Identity(b);
    EXPECT_GT(Avd(da, db), 0.05) << s.recipes()[e].name;
  }
}

TEST(IctSynthTest, StyleSwapChangesOnlyIntensityAndAsymmetry) {
  const IctSynth& s = Synth();
  const SubjectParams a = s.DrawSubject(0), b = s.DrawSubject(1);
  const Positions mine = s.Expression(a, a, 1);
  const Positions theirs = s.Expression(a, b, 1);
  EXPECT_GT(Avd(mine, theirs), 0.0);
  EXPECT_LT(Avd(mine, theirs), Avd(mine, s.Identity(a)));
}

TEST(IctSynthTest, GeneratesFaceScapeLayoutThatLoadsBack) {
  const std::string out = testing::TempDir() + "/ict-coupled";
  std::filesystem::remove_all(out);
  auto ds = GenerateIctCoupled(Synth(), out);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_EQ(ds->samples.size(), 4u * 20u);
  auto back = LoadFaceScape(out);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->samples.size(), ds->samples.size());
  for (size_t i = 0; i < ds->samples.size(); ++i) {
    ASSERT_EQ(back->samples[i].positions, ds->samples[i].positions) << i;
  }
  std::ifstream meta_in(out + "/metadata.json");
  const nlohmann::json meta = nlohmann::json::parse(meta_in);
  EXPECT_EQ(meta["seed"], 1);
  EXPECT_EQ(meta["subjects"].size(), 4u);
  EXPECT_EQ(meta["subjects"][2]["identity"].size(), 100u);
  EXPECT_EQ(meta["recipes"].size(), 20u);
  // The metadata regenerates the ground truth.
  SubjectParams p;
  for (double a : meta["subjects"][2]["identity"]) p.identity.push_back(a);
  p.intensity = meta["subjects"][2]["intensity"];
  p.asymmetry = meta["subjects"][2]["asymmetry"];
  const auto& ps = meta["subjects"][2]["pivot_shift_mm"];
  p.pivot_shift = Eigen::Vector3d(ps[0], ps[1], ps[2]);
  EXPECT_TRUE(Synth().Expression(p, p, 7).isApprox(
      ds->samples[2 * 20 + 7].positions, 1e-6f));
  // And so do the options read back from it.
  std::ifstream again(out + "/metadata.json");
  const std::string text((std::istreambuf_iterator<char>(again)),
                         std::istreambuf_iterator<char>());
  auto options = SynthOptionsFromMetadata(text);
  ASSERT_TRUE(options.ok()) << options.status();
  EXPECT_EQ(options->seed, Synth().options().seed);
  EXPECT_EQ(options->subjects, 4);
  EXPECT_EQ(options->scale_gain, Synth().options().scale_gain);
  EXPECT_EQ(options->law, CouplingLaw::kIctCoupled);
  EXPECT_EQ(options->expressions, ExpressionSet::kFaceScape);
  EXPECT_EQ(SynthOptionsFromMetadata("{\"generator\": \"x\"}").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SynthOptionsFromMetadata("not json").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(IctSynthTest, BlendOfOneShapeIsThatExpression) {
  auto model = LoadIctModel(testing::IctDataDir());
  ASSERT_TRUE(model.ok()) << model.status();
  SynthOptions opt;
  opt.expressions = ExpressionSet::kIctShapes;
  auto s = IctSynth::Create(*std::move(model), opt);
  ASSERT_TRUE(s.ok()) << s.status();
  const SubjectParams a = s->DrawSubject(1);
  const size_t shapes = s->model().blendshapes.size();
  for (int k : {0, 26, 45}) {  // browDown_L, jawOpen, mouthSmile_L
    std::vector<float> w(shapes, 0.0f);
    w[k] = 1.0f;
    auto blend = s->Blend(a, a, w);
    ASSERT_TRUE(blend.ok()) << blend.status();
    EXPECT_EQ(*blend, s->Expression(a, a, k + 1)) << s->recipes()[k + 1].name;
  }
  EXPECT_EQ(s->Blend(a, a, {1.0f}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(IctSynthTest, IctShapeSetHasEveryBlendshapeAlone) {
  auto model = LoadIctModel(testing::IctDataDir());
  ASSERT_TRUE(model.ok()) << model.status();
  SynthOptions opt;
  opt.subjects = 2;
  opt.expressions = ExpressionSet::kIctShapes;
  auto s = IctSynth::Create(*std::move(model), opt);
  ASSERT_TRUE(s.ok()) << s.status();
  const auto& r = s->recipes();
  ASSERT_EQ(r.size(), 54u);
  EXPECT_EQ(r[0].name, "neutral");
  const IctModel& m = s->model();
  SubjectParams plain;  // the template face, intensity 1, symmetric
  plain.identity.assign(100, 0.0);
  for (size_t k = 0; k < m.blendshape_names.size(); ++k) {
    ASSERT_EQ(r[k + 1].name, m.blendshape_names[k]);
    ASSERT_EQ(r[k + 1].terms.size(), 1u);
    if (m.blendshape_names[k] == "jawOpen") continue;  // the hinge
    // On the template itself the coupling is the identity: ICT's own shape.
    const Positions got = s->Expression(plain, plain, static_cast<int>(k) + 1);
    EXPECT_LT(Avd(got, m.neutral.positions + m.blendshapes[k]), 1e-3)
        << r[k + 1].name;
  }
  EXPECT_EQ(ParseExpressionSet("ict").value(), ExpressionSet::kIctShapes);
  EXPECT_EQ(ParseExpressionSet("arkit").status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune
