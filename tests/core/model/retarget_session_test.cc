#include "core/model/retarget_session.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"

namespace facetune {
namespace {

using ::facetune::testing::IctTestModel;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::shared_ptr<const FaceModel> Model(bool residual) {
  BundleContents contents = IctTestModel().contents;
  contents.architecture.residual = residual;
  auto m = FaceModel::Create(contents);
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

const std::vector<Positions>& Faces() { return IctTestModel().faces; }

bool BitIdentical(const Positions& a, const Positions& b) {
  return a.rows() == b.rows() &&
         std::memcmp(a.data(), b.data(), sizeof(float) * a.size()) == 0;
}

TEST(RetargetSessionTest, MeshFramesAreBitIdenticalToUnaryTransfer) {
  for (const bool residual : {false, true}) {
    const std::shared_ptr<const FaceModel> model = Model(residual);
    const Positions& avatar = Faces()[1];
    for (const bool with_neutral : {false, true}) {
      for (const float alpha : {1.0f, 0.6f}) {
        RetargetOptions o;
        o.alpha = alpha;
        if (with_neutral) o.performer_neutral = Faces()[6];
        auto session = RetargetSession::Create(model, avatar, o);
        ASSERT_TRUE(session.ok()) << session.status();
        for (int f = 2; f < 6; ++f) {
          auto got = (*session)->MeshFrame(f, Faces()[f]);
          ASSERT_TRUE(got.ok()) << got.status();
          TransferRequest r;
          r.contents = {avatar};
          r.alpha = alpha;
          if (with_neutral) {
            r.style = StyleFromChange{Faces()[f], Faces()[6]};
          } else {
            r.style = StyleFromMesh{Faces()[f]};
          }
          auto want = model->Transfer(r);
          ASSERT_TRUE(want.ok()) << want.status();
          EXPECT_TRUE(BitIdentical(*got, want->faces[0]))
              << "residual " << residual << ", neutral " << with_neutral
              << ", alpha " << alpha << ", frame " << f << ": max diff "
              << (*got - want->faces[0]).cwiseAbs().maxCoeff();
        }
      }
    }
  }
}

TEST(RetargetSessionTest, WeightFramesBlendTheAvatarsRig) {
  const std::shared_ptr<const FaceModel> model = Model(true);
  const Positions& avatar = Faces()[2];
  RetargetOptions o;
  o.weight_names = {"smile", "jaw_open"};
  auto session = RetargetSession::Create(model, avatar, o);
  ASSERT_TRUE(session.ok()) << session.status();
  auto rig = model->GenerateRig(GenerateRigRequest{avatar, {}});
  ASSERT_TRUE(rig.ok());
  const Positions& neutral = (*rig)[0];
  const Positions expected =
      neutral + 0.5f * ((*rig)[1] - neutral) + 0.25f * ((*rig)[2] - neutral);
  const std::vector<float> w = {0.5f, 0.25f};
  auto got = (*session)->WeightFrame(0, w);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_LE((*got - expected).cwiseAbs().maxCoeff(), 1e-4);
  const std::vector<float> zero = {0, 0};
  auto rest = (*session)->WeightFrame(1, zero);
  ASSERT_TRUE(rest.ok());
  EXPECT_TRUE(BitIdentical(*rest, neutral));
}

TEST(RetargetSessionTest, ArkitNamesDriveIctClasses) {
  BundleContents contents = IctTestModel().contents;
  contents.expressions = {"neutral", "browInnerUp_L", "browInnerUp_R"};
  auto model = FaceModel::Create(contents);
  ASSERT_TRUE(model.ok());
  const Positions& avatar = Faces()[3];
  RetargetOptions o;
  // Live Link Face writes PascalCase; tongueOut has no ICT shape.
  o.weight_names = {"BrowInnerUp", "tongueOut"};
  auto session = RetargetSession::Create(*model, avatar, o);
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_THAT((*session)->unused_weight_names(), ElementsAre("tongueOut"));
  auto rig = (*model)->GenerateRig(GenerateRigRequest{avatar, {}});
  ASSERT_TRUE(rig.ok());
  const Positions& n = (*rig)[0];
  const Positions expected = n + ((*rig)[1] - n) + ((*rig)[2] - n);
  const std::vector<float> w = {1.0f, 1.0f};
  auto got = (*session)->WeightFrame(0, w);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_LE((*got - expected).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(RetargetSessionTest, BadOptionsAndFramesAreRejectedByName) {
  const std::shared_ptr<const FaceModel> model = Model(false);
  const Positions& avatar = Faces()[1];
  RetargetOptions o;
  o.weight_names = {"smile", "frobnicate"};
  auto bad_name = RetargetSession::Create(model, avatar, o);
  EXPECT_EQ(bad_name.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad_name.status().message(), HasSubstr("weight_names[1]"));
  o.weight_names = {"tongueOut"};
  EXPECT_THAT(RetargetSession::Create(model, avatar, o).status().message(),
              HasSubstr("none of the 1 names drives a shape"));
  o = RetargetOptions();
  o.fps = 0;
  EXPECT_THAT(RetargetSession::Create(model, avatar, o).status().message(),
              HasSubstr("fps"));
  o = RetargetOptions();
  o.performer_neutral = Positions::Zero(10, 3);
  EXPECT_THAT(RetargetSession::Create(model, avatar, o).status().message(),
              HasSubstr("performer_neutral: 10 vertices"));
  EXPECT_THAT(
      RetargetSession::Create(model, Positions::Zero(5, 3), RetargetOptions())
          .status()
          .message(),
      HasSubstr("avatar: 5 vertices"));

  auto session = RetargetSession::Create(model, avatar, RetargetOptions());
  ASSERT_TRUE(session.ok());
  ASSERT_TRUE((*session)->MeshFrame(5, Faces()[2]).ok());
  EXPECT_THAT((*session)->MeshFrame(5, Faces()[2]).status().message(),
              HasSubstr("index 5 is not after the previous frame's (5)"));
  EXPECT_THAT(
      (*session)->MeshFrame(6, Positions::Zero(7, 3)).status().message(),
      HasSubstr("face: 7 vertices"));
  Positions nan = Faces()[2];
  nan(3, 1) = std::nanf("");
  EXPECT_THAT((*session)->MeshFrame(6, nan).status().message(),
              HasSubstr("face: vertex 3 has a non-finite coordinate"));
  const std::vector<float> w = {1.0f};
  EXPECT_THAT((*session)->WeightFrame(6, w).status().message(),
              HasSubstr("no weight_names"));
  // A rejected frame leaves the session as it was.
  EXPECT_TRUE((*session)->MeshFrame(6, Faces()[3]).ok());

  o = RetargetOptions();
  o.weight_names = {"smile", "jaw_open"};
  auto weights = RetargetSession::Create(model, avatar, o);
  ASSERT_TRUE(weights.ok());
  EXPECT_THAT((*weights)->WeightFrame(0, w).status().message(),
              HasSubstr("weights: 1 values; the session's weight_names has 2"));
  const std::vector<float> inf = {1.0f, INFINITY};
  EXPECT_THAT((*weights)->WeightFrame(0, inf).status().message(),
              HasSubstr("weights[1] is not finite"));
}

TEST(RetargetSessionTest, SmoothingPassesTheFirstFrameAndDampsJitter) {
  const std::shared_ptr<const FaceModel> model = Model(false);
  const Positions& avatar = Faces()[1];
  RetargetOptions plain_options;
  RetargetOptions smooth_options;
  smooth_options.smoothing = OneEuroOptions();
  auto plain = RetargetSession::Create(model, avatar, plain_options);
  auto smooth = RetargetSession::Create(model, avatar, smooth_options);
  ASSERT_TRUE(plain.ok() && smooth.ok());
  // A still performer with sensor noise: the smoothed output moves less
  // from frame to frame.
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 0.3f);
  double plain_motion = 0, smooth_motion = 0;
  Positions last_plain, last_smooth;
  for (int f = 0; f < 30; ++f) {
    Positions frame = Faces()[4];
    for (int64_t i = 0; i < frame.size(); ++i) frame.data()[i] += noise(rng);
    auto p = (*plain)->MeshFrame(f, frame);
    auto s = (*smooth)->MeshFrame(f, frame);
    ASSERT_TRUE(p.ok() && s.ok());
    if (f == 0) {
      EXPECT_TRUE(BitIdentical(*p, *s));
    } else {
      plain_motion += (*p - last_plain).norm();
      smooth_motion += (*s - last_smooth).norm();
    }
    last_plain = *p;
    last_smooth = *s;
  }
  EXPECT_LT(smooth_motion, 0.5 * plain_motion);
}

TEST(OneEuroFilterTest, FollowsAStepAndHoldsAConstant) {
  OneEuroFilter filter(OneEuroOptions{});
  const std::vector<float> a = {1.0f, -2.0f};
  EXPECT_THAT(filter.Filter(a, 0.0), ElementsAre(1.0f, -2.0f));
  EXPECT_THAT(filter.Filter(a, 0.1), ElementsAre(1.0f, -2.0f));
  const std::vector<float> b = {2.0f, -2.0f};
  std::vector<float> y;
  for (int i = 2; i < 200; ++i) y = filter.Filter(b, i * 0.01);
  EXPECT_NEAR(y[0], 2.0f, 1e-3);
  filter.Reset();
  EXPECT_THAT(filter.Filter(a, 5.0), ElementsAre(1.0f, -2.0f));
}

}  // namespace
}  // namespace facetune
