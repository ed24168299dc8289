#include "core/model/face_model.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>

#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "tests/core/model/test_generator.h"
#include "tests/core/model/test_model.h"

namespace facetune {
namespace {

using ::facetune::testing::IctTestGenerator;
using ::facetune::testing::IctTestModel;

class FaceModelTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = FaceModel::Create(IctTestModel().contents);
    ASSERT_TRUE(m.ok()) << m.status();
    model_ = new std::shared_ptr<const FaceModel>(*m);
  }
  static const FaceModel& model() { return **model_; }
  static const std::vector<Positions>& faces() { return IctTestModel().faces; }
  static std::shared_ptr<const FaceModel>* model_;
};
std::shared_ptr<const FaceModel>* FaceModelTest::model_ = nullptr;

double MaxDiff(const Positions& a, const Positions& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

void ExpectNear(const std::vector<Positions>& a,
                const std::vector<Positions>& b, double tol_mm) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].rows(), b[i].rows());
    EXPECT_LE(MaxDiff(a[i], b[i]), tol_mm) << "face " << i;
  }
}

std::vector<Positions> Slice(const std::vector<Positions>& f, size_t begin,
                             size_t end) {
  return std::vector<Positions>(f.begin() + begin, f.begin() + end);
}

// Decodes every content code of `codes` with the same style code.
std::vector<Positions> DecodeWithStyle(const FaceModel& m, Codes codes,
                                       const std::vector<float>& style) {
  for (auto& s : codes.style) s = style;
  auto out = m.Decode(codes);
  EXPECT_TRUE(out.ok()) << out.status();
  return out.ok() ? *out : std::vector<Positions>{};
}

TEST_F(FaceModelTest, ExposesTheBundlesMetadata) {
  EXPECT_EQ(model().name(), "test-ict");
  EXPECT_EQ(model().version(), 3);
  EXPECT_EQ(model().template_mesh().num_vertices(), 6706);
  EXPECT_EQ(model().expressions(),
            (std::vector<std::string>{"neutral", "smile", "jaw_open"}));
  EXPECT_EQ(model().neutral_expression(), 0);
  EXPECT_EQ(model().content_dim(), 4);
  EXPECT_EQ(model().style_dim(), 4);
}

TEST_F(FaceModelTest, BundleRoundTripGivesTheGeneratorsOutputs) {
  auto bytes = SerializeBundle(IctTestModel().contents);
  ASSERT_TRUE(bytes.ok());
  auto parsed = ParseBundle(*bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  auto m = FaceModel::Create(*parsed);
  ASSERT_TRUE(m.ok()) << m.status();
  const std::vector<Positions> in = Slice(faces(), 1, 4);
  auto codes = (*m)->Encode(in);
  ASSERT_TRUE(codes.ok()) << codes.status();
  auto out = (*m)->Decode(*codes);
  ASSERT_TRUE(out.ok()) << out.status();

  // The same computation on the in-memory module the weights came from.
  c10::InferenceMode guard;
  const BundleContents& c = IctTestModel().contents;
  const at::Tensor mean =
      at::from_blob(const_cast<float*>(c.mean.data()), {1, 6706, 3}).clone();
  const at::Tensor std =
      at::from_blob(const_cast<float*>(c.std.data()), {1, 6706, 3}).clone();
  at::Tensor x = at::empty({3, 6706, 3});
  for (int i = 0; i < 3; ++i) {
    x[i].copy_(at::from_blob(const_cast<float*>(in[i].data()), {6706, 3}));
  }
  x = (x - mean) / std;
  Generator g = IctTestGenerator();
  const at::Tensor content = g->content(x), style = g->style(x);
  const at::Tensor y = (g->decode(content, style) * std + mean).contiguous();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(codes->content[i][k], content[i][k].item<float>());
      EXPECT_EQ(codes->style[i][k], style[i][k].item<float>());
    }
    const Positions expected =
        Eigen::Map<const Positions>(y[i].data_ptr<float>(), 6706, 3);
    EXPECT_TRUE((*out)[i] == expected) << "face " << i;
  }
}

TEST_F(FaceModelTest, EncodeAndDecodeShapes) {
  auto codes = model().Encode(Slice(faces(), 0, 3));
  ASSERT_TRUE(codes.ok()) << codes.status();
  ASSERT_EQ(codes->content.size(), 3u);
  ASSERT_EQ(codes->style.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(codes->content[i].size(), 4u);
    EXPECT_EQ(codes->style[i].size(), 4u);
  }
  EXPECT_NE(codes->style[1], codes->style[2]);
  auto out = model().Decode(*codes);
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->size(), 3u);
  for (const Positions& p : *out) {
    EXPECT_EQ(p.rows(), 6706);
    EXPECT_TRUE(p.allFinite());
  }
  auto empty = model().Encode({});
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->content.empty());
  auto none = model().Decode(Codes{});
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST_F(FaceModelTest, TransferWithEveryStyleSource) {
  const std::vector<Positions> in = Slice(faces(), 1, 3);
  auto codes = model().Encode(in);
  ASSERT_TRUE(codes.ok());
  const auto& classes = IctTestModel().contents.class_styles;

  // From a mesh: its style code.
  auto target = model().Encode({faces()[5]});
  ASSERT_TRUE(target.ok());
  auto mesh = model().Transfer(in, StyleFromMesh{faces()[5]});
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  ExpectNear(*mesh, DecodeWithStyle(model(), *codes, target->style[0]), 1e-3);

  // From a code.
  const std::vector<float> code = {0.7f, -0.3f, 1.2f, 0.4f};
  auto from_code = model().Transfer(in, StyleFromCode{code});
  ASSERT_TRUE(from_code.ok()) << from_code.status();
  ExpectNear(*from_code, DecodeWithStyle(model(), *codes, code), 1e-3);

  // From a class: its mean code.
  auto smile = model().Transfer(in, StyleFromClass{"smile"});
  ASSERT_TRUE(smile.ok()) << smile.status();
  ExpectNear(*smile, DecodeWithStyle(model(), *codes, classes[1]), 1e-3);
  EXPECT_GT(MaxDiff((*smile)[0], (*from_code)[0]), 1e-3);

  // alpha = 0: the neutral class's code whatever the target; 0.5: halfway.
  auto zero = model().Transfer(in, StyleFromCode{code}, 0.0f);
  ASSERT_TRUE(zero.ok());
  const std::vector<Positions> neutral =
      DecodeWithStyle(model(), *codes, classes[0]);
  ExpectNear(*zero, neutral, 1e-3);
  auto zero_mesh = model().Transfer(in, StyleFromMesh{faces()[5]}, 0.0f);
  ASSERT_TRUE(zero_mesh.ok());
  ExpectNear(*zero_mesh, *zero, 0.0);
  std::vector<float> half(4);
  for (int k = 0; k < 4; ++k) half[k] = 0.5f * classes[0][k] + 0.5f * code[k];
  auto halfway = model().Transfer(in, StyleFromCode{code}, 0.5f);
  ASSERT_TRUE(halfway.ok());
  ExpectNear(*halfway, DecodeWithStyle(model(), *codes, half), 1e-3);
  EXPECT_GT(MaxDiff((*halfway)[0], neutral[0]), 1e-3);

  // Calls with the same inputs give the same outputs.
  auto again = model().Transfer(in, StyleFromClass{"smile"});
  ASSERT_TRUE(again.ok());
  ExpectNear(*again, *smile, 0.0);
}

TEST_F(FaceModelTest, NeutralizeWithTheClassMeanOrAGivenFace) {
  const std::vector<Positions> in = Slice(faces(), 2, 5);
  auto codes = model().Encode(in);
  ASSERT_TRUE(codes.ok());
  auto mean = model().Neutralize(in);
  ASSERT_TRUE(mean.ok()) << mean.status();
  ExpectNear(
      *mean,
      DecodeWithStyle(model(), *codes, IctTestModel().contents.class_styles[0]),
      1e-3);
  auto given = model().Neutralize(in, &faces()[0]);
  ASSERT_TRUE(given.ok()) << given.status();
  auto as_transfer = model().Transfer(in, StyleFromMesh{faces()[0]});
  ASSERT_TRUE(as_transfer.ok());
  ExpectNear(*given, *as_transfer, 1e-4);
  EXPECT_GT(MaxDiff((*given)[0], (*mean)[0]), 1e-3);
}

TEST_F(FaceModelTest, InterpolateInEachSpace) {
  const Positions& a = faces()[1];
  const Positions& b = faces()[6];
  auto codes = model().Encode({a, b});
  ASSERT_TRUE(codes.ok());
  const Codes ca{{codes->content[0]}, {codes->style[0]}};
  const Codes cb{{codes->content[1]}, {codes->style[1]}};
  const Codes ca_sb{{codes->content[0]}, {codes->style[1]}};
  const Codes cb_sa{{codes->content[1]}, {codes->style[0]}};
  auto decode = [&](const Codes& c) { return (*model().Decode(c))[0]; };

  auto both = model().Interpolate(a, b, {0.0f, 0.5f, 1.0f, 2.0f},
                                  InterpolationSpace::kBoth);
  ASSERT_TRUE(both.ok()) << both.status();
  ASSERT_EQ(both->size(), 4u);
  EXPECT_LE(MaxDiff((*both)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*both)[2], decode(cb)), 1e-3);
  EXPECT_TRUE((*both)[3].allFinite());  // t = 2 extrapolates
  EXPECT_GT(MaxDiff((*both)[3], (*both)[2]), 1e-3);
  EXPECT_GT(MaxDiff((*both)[1], (*both)[0]), 1e-3);

  auto content =
      model().Interpolate(a, b, {0.0f, 1.0f}, InterpolationSpace::kContent);
  ASSERT_TRUE(content.ok());
  EXPECT_LE(MaxDiff((*content)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*content)[1], decode(cb_sa)), 1e-3);
  auto style =
      model().Interpolate(a, b, {0.0f, 1.0f}, InterpolationSpace::kStyle);
  ASSERT_TRUE(style.ok());
  EXPECT_LE(MaxDiff((*style)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*style)[1], decode(ca_sb)), 1e-3);

  auto none = model().Interpolate(a, b, {}, InterpolationSpace::kBoth);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST_F(FaceModelTest, RejectsBadInputsWithClearMessages) {
  const Positions small = faces()[0].topRows(100);
  auto r = model().Encode({faces()[0], small});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find(
                "face 1: expected 6706 vertices (the template of model "
                "test-ict v3), got 100"),
            std::string::npos)
      << r.status();
  Positions nan = faces()[0];
  nan(17, 1) = std::numeric_limits<float>::quiet_NaN();
  r = model().Encode({nan});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("vertex 17"), std::string::npos)
      << r.status();
  Positions inf = faces()[0];
  inf(3, 0) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(model().Transfer({faces()[0]}, StyleFromMesh{inf}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(model().Transfer({small}, StyleFromClass{"smile"}).status().code(),
            absl::StatusCode::kInvalidArgument);

  auto unknown = model().Transfer({faces()[0]}, StyleFromClass{"frown"});
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("frown"), std::string::npos);
  EXPECT_NE(unknown.status().message().find("neutral, smile, jaw_open"),
            std::string::npos)
      << unknown.status();

  auto short_code = model().Transfer({faces()[0]}, StyleFromCode{{1.0f, 2.0f}});
  EXPECT_EQ(short_code.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(short_code.status().message().find("2 values"), std::string::npos)
      << short_code.status();
  EXPECT_EQ(model()
                .Transfer({faces()[0]}, StyleFromCode{{0, 0, 0, 0}},
                          std::numeric_limits<float>::quiet_NaN())
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);

  Codes mismatched{{{0, 0, 0, 0}}, {}};
  EXPECT_EQ(model().Decode(mismatched).status().code(),
            absl::StatusCode::kInvalidArgument);
  Codes wrong{{{0, 0, 0}}, {{0, 0, 0, 0}}};
  EXPECT_EQ(model().Decode(wrong).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(model().Neutralize({faces()[0]}, &small).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      model()
          .Interpolate(faces()[0], small, {0.5f}, InterpolationSpace::kBoth)
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      model()
          .Interpolate(faces()[0], faces()[1], {NAN}, InterpolationSpace::kBoth)
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
}

TEST_F(FaceModelTest, CreateRejectsBundlesThatDoNotLoad) {
  BundleContents c = IctTestModel().contents;
  c.generator_weights = "not a torch archive";
  auto r = FaceModel::Create(c);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
      << r.status();

  c = IctTestModel().contents;  // weights of another architecture
  c.architecture.hidden = 64;
  r = FaceModel::Create(c);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
      << r.status();
  EXPECT_NE(r.status().message().find("do not match the architecture: "
                                      "fc_c.0.weight is [128, 1728] in the "
                                      "weights, the architecture needs [64, "
                                      "1728]"),
            std::string::npos)
      << r.status();

  c = IctTestModel().contents;
  c.architecture.spiral_length = 7;
  r = FaceModel::Create(c);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument)
      << r.status();

  c = IctTestModel().contents;
  c.level_spirals[2] = c.level_spirals[1];
  EXPECT_FALSE(FaceModel::Create(c).ok());

  c = IctTestModel().contents;
  c.hierarchy[40] ^= 1;
  EXPECT_FALSE(FaceModel::Create(c).ok());

  c = IctTestModel().contents;
  c.class_styles.pop_back();
  EXPECT_EQ(FaceModel::Create(c).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(FaceModelTest, ConcurrentTransfersMatchASerialCall) {
  const std::vector<Positions> in = Slice(faces(), 0, 2);
  const StyleSource style = StyleFromMesh{faces()[4]};
  auto serial = model().Transfer(in, style, 0.8f);
  ASSERT_TRUE(serial.ok());
  constexpr int kThreads = 4, kCalls = 5;
  std::vector<std::vector<std::vector<Positions>>> results(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < kCalls; ++k) {
        auto r = model().Transfer(in, style, 0.8f);
        results[t].push_back(r.ok() ? *r : std::vector<Positions>{});
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    for (int k = 0; k < kCalls; ++k) {
      ASSERT_EQ(results[t][k].size(), 2u) << t << " " << k;
      for (int i = 0; i < 2; ++i) {
        EXPECT_TRUE(results[t][k][i] == (*serial)[i]) << t << " " << k;
      }
    }
  }
}

TEST_F(FaceModelTest, ClassStyleIsTheBundlesCode) {
  auto smile = model().ClassStyle("smile");
  ASSERT_TRUE(smile.ok()) << smile.status();
  EXPECT_EQ(*smile, IctTestModel().contents.class_styles[1]);
  EXPECT_EQ(model().ClassStyle("frown").status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(FaceModelTest, TransferWithCodesMatchesTransferAndUsesTheNeutral) {
  const std::vector<Positions> in = Slice(faces(), 1, 3);
  const std::vector<float> code = {0.3f, -0.2f, 0.1f, 0.5f};
  auto plain = model().Transfer(in, StyleFromCode{code}, 0.5f);
  ASSERT_TRUE(plain.ok());
  auto with = model().TransferWithCodes(in, StyleFromCode{code}, 0.5f,
                                        NeutralFromClass{});
  ASSERT_TRUE(with.ok()) << with.status();
  ExpectNear(with->faces, *plain, 1e-4);
  auto codes = model().Encode(in);
  ASSERT_TRUE(codes.ok());
  ASSERT_EQ(with->codes.content.size(), 2u);
  ASSERT_EQ(with->codes.style.size(), 2u);
  const auto& neutral = IctTestModel().contents.class_styles[0];
  for (int i = 0; i < 2; ++i) {
    for (int d = 0; d < 4; ++d) {
      EXPECT_NEAR(with->codes.content[i][d], codes->content[i][d], 1e-5);
      EXPECT_NEAR(with->codes.style[i][d],
                  neutral[d] + 0.5f * (code[d] - neutral[d]), 1e-5);
    }
  }
  // A neutral code: s = n + alpha (target - n).
  const std::vector<float> n = {1.0f, 1.0f, -1.0f, 0.0f};
  auto own = model().TransferWithCodes(in, StyleFromClass{"smile"}, 0.0f,
                                       StyleFromCode{n});
  ASSERT_TRUE(own.ok());
  ExpectNear(own->faces, DecodeWithStyle(model(), *codes, n), 1e-3);
  // alpha = 1 ignores the neutral, even an invalid one.
  auto ignored = model().TransferWithCodes(in, StyleFromCode{code}, 1.0f,
                                           StyleFromCode{{1.0f}});
  ASSERT_TRUE(ignored.ok()) << ignored.status();
  ExpectNear(ignored->faces, DecodeWithStyle(model(), *codes, code), 1e-3);
  EXPECT_EQ(model()
                .TransferWithCodes(in, StyleFromCode{code}, 0.5f,
                                   StyleFromCode{{1.0f}})
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(model()
                .TransferWithCodes(in, StyleFromClass{"nope"}, 1.0f,
                                   NeutralFromClass{})
                .status()
                .code(),
            absl::StatusCode::kNotFound);
}

TEST_F(FaceModelTest, NeutralizeWithASourceMatchesThePointerForm) {
  const std::vector<Positions> in = Slice(faces(), 2, 4);
  auto by_face =
      model().Neutralize(in, NeutralSource{StyleFromMesh{faces()[0]}});
  auto by_pointer = model().Neutralize(in, &faces()[0]);
  ASSERT_TRUE(by_face.ok() && by_pointer.ok());
  ExpectNear(*by_face, *by_pointer, 1e-4);
  auto by_class = model().Neutralize(in, NeutralSource{NeutralFromClass{}});
  auto mean = model().Neutralize(in);
  ASSERT_TRUE(by_class.ok() && mean.ok());
  ExpectNear(*by_class, *mean, 1e-5);
}

TEST_F(FaceModelTest, InterpolateFromCodesMatchesFromFaces) {
  auto codes = model().Encode({faces()[1], faces()[6]});
  ASSERT_TRUE(codes.ok());
  const FaceCodes a{codes->content[0], codes->style[0]};
  const std::vector<float> t = {0.0f, 0.25f, 1.0f};
  for (InterpolationSpace space :
       {InterpolationSpace::kContent, InterpolationSpace::kStyle,
        InterpolationSpace::kBoth}) {
    auto faces_form = model().Interpolate(faces()[1], faces()[6], t, space);
    auto mixed =
        model().Interpolate(FaceSource{a}, FaceSource{faces()[6]}, t, space);
    ASSERT_TRUE(faces_form.ok() && mixed.ok()) << mixed.status();
    ExpectNear(*mixed, *faces_form, 1e-3);
  }
  EXPECT_EQ(
      model()
          .Interpolate(FaceSource{FaceCodes{{1.0f}, {1.0f}}},
                       FaceSource{faces()[6]}, t, InterpolationSpace::kBoth)
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
}

TEST_F(FaceModelTest, GenerateRigGivesEveryClassInOrder) {
  auto codes = model().Encode({faces()[3]});
  ASSERT_TRUE(codes.ok());
  const auto& classes = IctTestModel().contents.class_styles;
  auto all = model().GenerateRig(faces()[3], {});
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    ExpectNear({(*all)[k]}, DecodeWithStyle(model(), *codes, classes[k]), 1e-3);
  }
  auto some = model().GenerateRig(faces()[3], {"jaw_open", "neutral"}, 0.5f);
  ASSERT_TRUE(some.ok());
  ASSERT_EQ(some->size(), 2u);
  std::vector<float> half(4);
  for (int d = 0; d < 4; ++d) {
    half[d] = classes[0][d] + 0.5f * (classes[2][d] - classes[0][d]);
  }
  ExpectNear({(*some)[0]}, DecodeWithStyle(model(), *codes, half), 1e-3);
  ExpectNear({(*some)[1]}, DecodeWithStyle(model(), *codes, classes[0]), 1e-3);
  EXPECT_EQ(model().GenerateRig(faces()[3], {"smile", "frown"}).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(model().GenerateRig(faces()[3], {}, std::nanf("")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The same bundle served with the residual option: every translation is the
// input face plus the decoder's change of expression.
TEST_F(FaceModelTest, ResidualTranslationKeepsTheInputAndAddsTheChange) {
  BundleContents contents = IctTestModel().contents;
  contents.architecture.residual = true;
  auto created = FaceModel::Create(contents);
  ASSERT_TRUE(created.ok()) << created.status();
  const FaceModel& residual = **created;
  EXPECT_TRUE(residual.residual());
  EXPECT_FALSE(model().residual());
  const Positions& x = faces()[1];
  const Positions& other = faces()[2];
  // Its own style: the face itself, to float rounding (the decoder's
  // output for these untrained weights is far from x).
  auto own = residual.Transfer({x}, StyleFromMesh{x});
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_LE(MaxDiff((*own)[0], x), 1e-4);
  auto plain_own = model().Transfer({x}, StyleFromMesh{x});
  ASSERT_TRUE(plain_own.ok());
  EXPECT_GT(MaxDiff((*plain_own)[0], x), 1e-2);

  // Another face's style: x + G(c, s) - G(c, s_x), from the plain model.
  auto plain = model().Transfer({x}, StyleFromMesh{other});
  ASSERT_TRUE(plain.ok());
  const Positions expected = x + ((*plain)[0] - (*plain_own)[0]);
  auto moved = residual.Transfer({x, x}, StyleFromMesh{other});
  ASSERT_TRUE(moved.ok()) << moved.status();
  ExpectNear(*moved, {expected, expected}, 1e-3);
  auto with_codes = residual.TransferWithCodes({x}, StyleFromMesh{other}, 1.0f,
                                               NeutralFromClass{});
  ASSERT_TRUE(with_codes.ok());
  ExpectNear(with_codes->faces, {expected}, 1e-3);

  // Neutralize and GenerateRig translate the same way.
  auto plain_neutral = model().Neutralize({x});
  auto neutral = residual.Neutralize({x});
  ASSERT_TRUE(plain_neutral.ok() && neutral.ok());
  ExpectNear(*neutral, {x + ((*plain_neutral)[0] - (*plain_own)[0])}, 1e-3);
  auto plain_rig = model().GenerateRig(x, {});
  auto rig = residual.GenerateRig(x, {});
  ASSERT_TRUE(plain_rig.ok() && rig.ok());
  ASSERT_EQ(rig->size(), plain_rig->size());
  for (size_t k = 0; k < rig->size(); ++k) {
    ExpectNear({(*rig)[k]}, {x + ((*plain_rig)[k] - (*plain_own)[0])}, 1e-3);
  }
  // Decode has no input face: unchanged.
  auto codes = model().Encode({x});
  ASSERT_TRUE(codes.ok());
  auto d1 = model().Decode(*codes);
  auto d2 = residual.Decode(*codes);
  ASSERT_TRUE(d1.ok() && d2.ok());
  ExpectNear(*d2, *d1, 1e-5);
}

TEST_F(FaceModelTest, TransferRelativeAddsTheSourcesChangeOfStyle) {
  const Positions& x = faces()[1];
  const Positions& src = faces()[4];
  const Positions& src_neutral = faces()[6];
  auto codes = model().Encode({x, src, src_neutral});
  ASSERT_TRUE(codes.ok());
  // s = s_x + alpha * (s_src - s_src_neutral), then decoded.
  for (float alpha : {1.0f, 0.5f}) {
    std::vector<float> s = codes->style[0];
    for (size_t d = 0; d < s.size(); ++d) {
      s[d] += alpha * (codes->style[1][d] - codes->style[2][d]);
    }
    Codes one{{codes->content[0]}, {s}};
    auto expected = model().Decode(one);
    auto got = model().TransferRelative({x, x}, src, src_neutral, alpha);
    ASSERT_TRUE(expected.ok() && got.ok()) << got.status();
    ExpectNear(*got, {(*expected)[0], (*expected)[0]}, 1e-3);
  }
  // No change of style: the face's own reconstruction (residual: itself).
  auto same = model().TransferRelative({x}, src, src);
  auto own = model().Transfer({x}, StyleFromMesh{x});
  ASSERT_TRUE(same.ok() && own.ok());
  ExpectNear(*same, *own, 1e-3);
  BundleContents contents = IctTestModel().contents;
  contents.architecture.residual = true;
  auto residual = FaceModel::Create(contents);
  ASSERT_TRUE(residual.ok());
  auto kept = (*residual)->TransferRelative({x}, src, src);
  ASSERT_TRUE(kept.ok());
  EXPECT_LE(MaxDiff((*kept)[0], x), 1e-4);
  // Bad inputs name what is wrong.
  const Positions short_face = x.topRows(100);
  auto bad = model().TransferRelative({x}, src, short_face);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("source neutral face"), std::string::npos)
      << bad.status();
  EXPECT_EQ(model().TransferRelative({x}, src, src, std::nanf("")).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto none = model().TransferRelative({}, src, src_neutral);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST_F(FaceModelTest, TransferRelativeKeepsTheSourcesSupport) {
  const Positions& x = faces()[1];
  const Positions& src_neutral = faces()[6];
  // A source that moves only its first 500 vertices: by 1 mm, and the next
  // 100 by 0.05 mm.
  Positions src = src_neutral;
  src.topRows(500).col(2).array() += 1.0f;
  src.middleRows(500, 100).col(2).array() += 0.05f;
  const float tau = 0.2f;
  auto plain = model().TransferRelative({x}, src, src_neutral);
  auto kept = model().TransferRelative({x}, src, src_neutral, 1.0f, tau);
  ASSERT_TRUE(plain.ok() && kept.ok()) << kept.status();
  const Positions& p = (*plain)[0];
  const Positions& k = (*kept)[0];
  // Moved by >= tau: the plain translation.
  EXPECT_LE(MaxDiff(k.topRows(500), p.topRows(500)), 1e-5);
  // Moved by 0.05 mm = tau / 4: a quarter of the change.
  const Positions quarter =
      x.middleRows(500, 100) +
      0.25f * (p.middleRows(500, 100) - x.middleRows(500, 100));
  // (float rounding of the 0.05 mm offset on ~100 mm coordinates)
  EXPECT_LE(MaxDiff(k.middleRows(500, 100), quarter), 2e-4);
  // Left still by the source: exactly the content face.
  const int64_t rest = x.rows() - 600;
  EXPECT_EQ(MaxDiff(k.bottomRows(rest), x.bottomRows(rest)), 0.0);
  // ... where the plain translation moves it.
  EXPECT_GT(MaxDiff(p.bottomRows(rest), x.bottomRows(rest)), 1e-3);
  for (float bad : {-0.1f, std::nanf(""), INFINITY}) {
    auto status = model().TransferRelative({x}, src, src_neutral, 1.0f, bad);
    EXPECT_EQ(status.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(status.status().message().find("support_mm"), std::string::npos)
        << status.status();
  }
}

}  // namespace
}  // namespace facetune
