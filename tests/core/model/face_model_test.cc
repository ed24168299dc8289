#include "core/model/face_model.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>

#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "core/nn/face_normalization.h"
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

// `status` has `code` and a message containing `part`.
void ExpectStatus(const absl::Status& status, absl::StatusCode code,
                  const std::string& part) {
  EXPECT_EQ(status.code(), code) << status;
  EXPECT_NE(status.message().find(part), std::string::npos) << status;
}

std::vector<Positions> Slice(const std::vector<Positions>& f, size_t begin,
                             size_t end) {
  return std::vector<Positions>(f.begin() + begin, f.begin() + end);
}

// Decodes every content code of `codes` with the same style code.
std::vector<Positions> DecodeWithStyle(const FaceModel& m,
                                       std::vector<FaceCodes> codes,
                                       const std::vector<float>& style) {
  for (FaceCodes& c : codes) c.style = style;
  auto out = m.Decode(DecodeRequest{codes});
  EXPECT_TRUE(out.ok()) << out.status();
  return out.ok() ? *out : std::vector<Positions>{};
}

// The change of expression from `neutral` to `face`, without the support
// rule (support_mm = 0) unless one is given.
StyleFromChange Change(const Positions& face, const Positions& neutral,
                       float support_mm = 0.0f) {
  return StyleFromChange{face, neutral, support_mm};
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
  EXPECT_EQ(model().topology_name(),
            "the template of model 'test-ict' version 3: 6706 vertices, 13120 "
            "triangles");
}

TEST_F(FaceModelTest, BundleRoundTripGivesTheGeneratorsOutputs) {
  auto bytes = SerializeBundle(IctTestModel().contents);
  ASSERT_TRUE(bytes.ok());
  auto parsed = ParseBundle(*bytes);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  auto m = FaceModel::Create(*parsed);
  ASSERT_TRUE(m.ok()) << m.status();
  const std::vector<Positions> in = Slice(faces(), 1, 4);
  auto codes = (*m)->Encode(EncodeRequest{in});
  ASSERT_TRUE(codes.ok()) << codes.status();
  ASSERT_EQ(codes->size(), 3u);
  auto out = (*m)->Decode(DecodeRequest{*codes});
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
  x = NormalizeFaces(x, mean, std);
  Generator g = IctTestGenerator();
  const at::Tensor content = g->content(x), style = g->style(x);
  const at::Tensor y =
      DenormalizeFaces(g->decode(content, style), mean, std).contiguous();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ((*codes)[i].content[k], content[i][k].item<float>());
      EXPECT_EQ((*codes)[i].style[k], style[i][k].item<float>());
    }
    const Positions expected =
        Eigen::Map<const Positions>(y[i].data_ptr<float>(), 6706, 3);
    EXPECT_TRUE((*out)[i] == expected) << "face " << i;
  }
}

TEST_F(FaceModelTest, EncodeAndDecodeShapes) {
  auto codes = model().Encode(EncodeRequest{Slice(faces(), 0, 3)});
  ASSERT_TRUE(codes.ok()) << codes.status();
  ASSERT_EQ(codes->size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ((*codes)[i].content.size(), 4u);
    EXPECT_EQ((*codes)[i].style.size(), 4u);
  }
  EXPECT_NE((*codes)[1].style, (*codes)[2].style);
  auto out = model().Decode(DecodeRequest{*codes});
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->size(), 3u);
  for (const Positions& p : *out) {
    EXPECT_EQ(p.rows(), 6706);
    EXPECT_TRUE(p.allFinite());
  }
  // Empty batches are rejected.
  auto empty = model().Encode(EncodeRequest{});
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(empty.status().message(), "meshes: at least one mesh is required");
  auto none = model().Decode(DecodeRequest{});
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(none.status().message(), "codes: at least one code is required");
}

TEST_F(FaceModelTest, TransferWithEveryStyleSource) {
  const std::vector<Positions> in = Slice(faces(), 1, 3);
  auto codes = model().Encode(EncodeRequest{in});
  ASSERT_TRUE(codes.ok());
  const auto& classes = IctTestModel().contents.class_styles;

  // From a mesh: its style code.
  auto target = model().Encode(EncodeRequest{{faces()[5]}});
  ASSERT_TRUE(target.ok());
  auto mesh = model().Transfer(TransferRequest{in, StyleFromMesh{faces()[5]}});
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  ExpectNear(mesh->faces, DecodeWithStyle(model(), *codes, (*target)[0].style),
             1e-3);

  // From a code.
  const std::vector<float> code = {0.7f, -0.3f, 1.2f, 0.4f};
  auto from_code = model().Transfer(TransferRequest{in, StyleFromCode{code}});
  ASSERT_TRUE(from_code.ok()) << from_code.status();
  ExpectNear(from_code->faces, DecodeWithStyle(model(), *codes, code), 1e-3);

  // From a class: its mean code.
  auto smile = model().Transfer(TransferRequest{in, StyleFromClass{"smile"}});
  ASSERT_TRUE(smile.ok()) << smile.status();
  ExpectNear(smile->faces, DecodeWithStyle(model(), *codes, classes[1]), 1e-3);
  EXPECT_GT(MaxDiff(smile->faces[0], from_code->faces[0]), 1e-3);

  // alpha = 0: the neutral class's code whatever the target; 0.5: halfway.
  auto zero = model().Transfer(TransferRequest{in, StyleFromCode{code}, 0.0f});
  ASSERT_TRUE(zero.ok());
  const std::vector<Positions> neutral =
      DecodeWithStyle(model(), *codes, classes[0]);
  ExpectNear(zero->faces, neutral, 1e-3);
  auto zero_mesh =
      model().Transfer(TransferRequest{in, StyleFromMesh{faces()[5]}, 0.0f});
  ASSERT_TRUE(zero_mesh.ok());
  ExpectNear(zero_mesh->faces, zero->faces, 0.0);
  std::vector<float> half(4);
  for (int k = 0; k < 4; ++k) half[k] = 0.5f * classes[0][k] + 0.5f * code[k];
  auto halfway =
      model().Transfer(TransferRequest{in, StyleFromCode{code}, 0.5f});
  ASSERT_TRUE(halfway.ok());
  ExpectNear(halfway->faces, DecodeWithStyle(model(), *codes, half), 1e-3);
  EXPECT_GT(MaxDiff(halfway->faces[0], neutral[0]), 1e-3);

  // Calls with the same inputs give the same outputs.
  auto again = model().Transfer(TransferRequest{in, StyleFromClass{"smile"}});
  ASSERT_TRUE(again.ok());
  ExpectNear(again->faces, smile->faces, 0.0);
}

TEST_F(FaceModelTest, NeutralizeWithTheClassMeanOrAGivenFace) {
  const std::vector<Positions> in = Slice(faces(), 2, 5);
  auto codes = model().Encode(EncodeRequest{in});
  ASSERT_TRUE(codes.ok());
  auto mean = model().Neutralize(NeutralizeRequest{in});
  ASSERT_TRUE(mean.ok()) << mean.status();
  ExpectNear(
      *mean,
      DecodeWithStyle(model(), *codes, IctTestModel().contents.class_styles[0]),
      1e-3);
  // The neutral class is the class's code given as a code.
  auto by_code = model().Neutralize(NeutralizeRequest{
      in, StyleFromCode{IctTestModel().contents.class_styles[0]}});
  ASSERT_TRUE(by_code.ok()) << by_code.status();
  ExpectNear(*by_code, *mean, 1e-5);
  auto given =
      model().Neutralize(NeutralizeRequest{in, StyleFromMesh{faces()[0]}});
  ASSERT_TRUE(given.ok()) << given.status();
  auto as_transfer =
      model().Transfer(TransferRequest{in, StyleFromMesh{faces()[0]}});
  ASSERT_TRUE(as_transfer.ok());
  ExpectNear(*given, as_transfer->faces, 1e-4);
  EXPECT_GT(MaxDiff((*given)[0], (*mean)[0]), 1e-3);
  auto empty = model().Neutralize(NeutralizeRequest{});
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(empty.status().message(), "meshes: at least one mesh is required");
}

TEST_F(FaceModelTest, InterpolateInEachSpace) {
  const Positions& a = faces()[1];
  const Positions& b = faces()[6];
  auto codes = model().Encode(EncodeRequest{{a, b}});
  ASSERT_TRUE(codes.ok());
  const FaceCodes& ca = (*codes)[0];
  const FaceCodes& cb = (*codes)[1];
  const FaceCodes ca_sb{ca.content, cb.style};
  const FaceCodes cb_sa{cb.content, ca.style};
  auto decode = [&](const FaceCodes& c) {
    return (*model().Decode(DecodeRequest{{c}}))[0];
  };

  auto both = model().Interpolate(InterpolateRequest{
      a, b, {0.0f, 0.5f, 1.0f, 2.0f}, InterpolationSpace::kBoth});
  ASSERT_TRUE(both.ok()) << both.status();
  ASSERT_EQ(both->size(), 4u);
  EXPECT_LE(MaxDiff((*both)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*both)[2], decode(cb)), 1e-3);
  EXPECT_TRUE((*both)[3].allFinite());  // t = 2 extrapolates
  EXPECT_GT(MaxDiff((*both)[3], (*both)[2]), 1e-3);
  EXPECT_GT(MaxDiff((*both)[1], (*both)[0]), 1e-3);

  auto content = model().Interpolate(
      InterpolateRequest{a, b, {0.0f, 1.0f}, InterpolationSpace::kContent});
  ASSERT_TRUE(content.ok());
  EXPECT_LE(MaxDiff((*content)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*content)[1], decode(cb_sa)), 1e-3);
  auto style = model().Interpolate(
      InterpolateRequest{a, b, {0.0f, 1.0f}, InterpolationSpace::kStyle});
  ASSERT_TRUE(style.ok());
  EXPECT_LE(MaxDiff((*style)[0], decode(ca)), 1e-3);
  EXPECT_LE(MaxDiff((*style)[1], decode(ca_sb)), 1e-3);

  auto none = model().Interpolate(
      InterpolateRequest{a, b, {}, InterpolationSpace::kBoth});
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(none.status().message(), "t: at least one value is required");
}

TEST_F(FaceModelTest, RejectsBadInputsWithClearMessages) {
  const Positions small = faces()[0].topRows(100);
  auto r = model().Encode(EncodeRequest{{faces()[0], small}});
  ExpectStatus(r.status(), absl::StatusCode::kInvalidArgument,
               "meshes[1]: 100 vertices; expected a mesh of the template of "
               "model 'test-ict' version 3: 6706 vertices, 13120 triangles");
  Positions nan = faces()[0];
  nan(17, 1) = std::numeric_limits<float>::quiet_NaN();
  r = model().Encode(EncodeRequest{{nan}});
  ExpectStatus(r.status(), absl::StatusCode::kInvalidArgument,
               "meshes[0]: vertex 17 has a non-finite coordinate");
  Positions inf = faces()[0];
  inf(3, 0) = std::numeric_limits<float>::infinity();
  ExpectStatus(model()
                   .Transfer(TransferRequest{{faces()[0]}, StyleFromMesh{inf}})
                   .status(),
               absl::StatusCode::kInvalidArgument,
               "style.mesh: vertex 3 has a non-finite coordinate");
  ExpectStatus(model()
                   .Transfer(TransferRequest{{small}, StyleFromClass{"smile"}})
                   .status(),
               absl::StatusCode::kInvalidArgument, "contents[0]: 100 vertices");

  auto unknown =
      model().Transfer(TransferRequest{{faces()[0]}, StyleFromClass{"frown"}});
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("frown"), std::string::npos);
  EXPECT_NE(unknown.status().message().find("neutral, smile, jaw_open"),
            std::string::npos)
      << unknown.status();

  auto short_code = model().Transfer(
      TransferRequest{{faces()[0]}, StyleFromCode{{1.0f, 2.0f}}});
  ExpectStatus(
      short_code.status(), absl::StatusCode::kInvalidArgument,
      "style.code.values: expected 4 floats (model 'test-ict' version 3), "
      "got 2");
  ExpectStatus(
      model()
          .Transfer(TransferRequest{{faces()[0]},
                                    StyleFromCode{{0, 0, 0, 0}},
                                    std::numeric_limits<float>::quiet_NaN()})
          .status(),
      absl::StatusCode::kInvalidArgument, "alpha must be finite");

  const FaceCodes mismatched{{0, 0, 0, 0}, {}};
  ExpectStatus(model().Decode(DecodeRequest{{mismatched}}).status(),
               absl::StatusCode::kInvalidArgument,
               "codes[0].style: expected 4 floats (model 'test-ict' version "
               "3), got 0");
  const FaceCodes wrong{{0, 0, 0}, {0, 0, 0, 0}};
  ExpectStatus(model().Decode(DecodeRequest{{wrong}}).status(),
               absl::StatusCode::kInvalidArgument,
               "codes[0].content: expected 4 floats (model 'test-ict' version "
               "3), got 3");
  ExpectStatus(
      model()
          .Neutralize(NeutralizeRequest{{faces()[0]}, StyleFromMesh{small}})
          .status(),
      absl::StatusCode::kInvalidArgument, "neutral.face: 100 vertices");
  ExpectStatus(model()
                   .Interpolate(InterpolateRequest{
                       faces()[0], small, {0.5f}, InterpolationSpace::kBoth})
                   .status(),
               absl::StatusCode::kInvalidArgument, "end.mesh: 100 vertices");
  ExpectStatus(
      model()
          .Interpolate(InterpolateRequest{
              faces()[0], faces()[1], {NAN}, InterpolationSpace::kBoth})
          .status(),
      absl::StatusCode::kInvalidArgument, "t[0] is not finite");
}

TEST_F(FaceModelTest, MalformedValuesComeBeforeUnknownNames) {
  // A malformed value is InvalidArgument even when a name is unknown too.
  auto r = model().Transfer(
      TransferRequest{{faces()[0]}, StyleFromClass{"frown"}, std::nanf("")});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("alpha must be finite"),
            std::string::npos)
      << r.status();
  r = model().Transfer(TransferRequest{
      {faces()[0]}, StyleFromClass{"frown"}, 0.5f, StyleFromCode{{1.0f}}});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("neutral.code.values"), std::string::npos)
      << r.status();
  auto rig = model().GenerateRig(
      GenerateRigRequest{faces()[0], {"frown"}, 0.5f, StyleFromCode{{1.0f}}});
  EXPECT_EQ(rig.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(rig.status().message().find("neutral.code.values"),
            std::string::npos)
      << rig.status();
  // Then the name.
  r = model().Transfer(TransferRequest{{faces()[0]}, StyleFromClass{"frown"}});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
}

TEST_F(FaceModelTest, ResultsThatOverflowAreInvalidArgument) {
  // Finite inputs far beyond the model's range overflow float32 in the
  // network. No operation returns a non-finite value: the request is refused
  // (tests/fuzz/service_request_fuzzer found Interpolate answering INTERNAL,
  // the server failing to encode a NaN mesh).
  const float huge = 3e38f;
  const std::vector<float> code(4, huge);
  const absl::StatusCode invalid = absl::StatusCode::kInvalidArgument;
  Positions far = faces()[1];
  far.col(0).setConstant(huge);
  far.col(1).setConstant(-huge);
  SCOPED_TRACE("Decode");
  ExpectStatus(model().Decode(DecodeRequest{{FaceCodes{code, code}}}).status(),
               invalid, "result 0 is not finite");
  SCOPED_TRACE("Encode");
  ExpectStatus(model().Encode(EncodeRequest{{faces()[0], far}}).status(),
               invalid, "the codes of result 1 are not finite");
  SCOPED_TRACE("Neutralize");
  ExpectStatus(model().Neutralize(NeutralizeRequest{{far}}).status(), invalid,
               "result 0 is not finite");
  SCOPED_TRACE("Transfer");
  ExpectStatus(model()
                   .Transfer(TransferRequest{{faces()[0]}, StyleFromCode{code}})
                   .status(),
               invalid, "result 0 is not finite");
  SCOPED_TRACE("Interpolate");
  ExpectStatus(
      model()
          .Interpolate(InterpolateRequest{
              faces()[0], faces()[1], {0.0f, huge}, InterpolationSpace::kBoth})
          .status(),
      invalid, "result 1 is not finite");
  SCOPED_TRACE("GenerateRig");
  ExpectStatus(
      model().GenerateRig(GenerateRigRequest{faces()[0], {}, huge}).status(),
      invalid, "is not finite");
}

TEST_F(FaceModelTest, GenerateRigKeepsEachClassSupport) {
  BundleContents c = IctTestModel().contents;
  const int64_t v = c.template_mesh.num_vertices();
  // Class 2 (jaw_open) keeps vertices < 100 whole, the rest not at all;
  // class 1 (smile) keeps nothing.
  c.class_support.assign(c.expressions.size() * v, 255);
  for (int64_t j = 100; j < v; ++j) c.class_support[2 * v + j] = 0;
  for (int64_t j = 0; j < v; ++j) c.class_support[1 * v + j] = 0;
  auto m = FaceModel::Create(c);
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_TRUE((*m)->has_class_support());
  EXPECT_FALSE(model().has_class_support());
  // Max |a - b| over every coordinate.
  const auto diff = [](const Positions& a, const Positions& b) {
    return (a - b).cwiseAbs().maxCoeff();
  };
  GenerateRigRequest r{faces()[3], {"jaw_open", "smile", "neutral"}};
  auto kept = (*m)->GenerateRig(r);
  ASSERT_TRUE(kept.ok()) << kept.status();
  ASSERT_EQ(kept->size(), 3u);
  r.class_support = false;
  auto plain = (*m)->GenerateRig(r);
  ASSERT_TRUE(plain.ok());
  const Positions& n = (*kept)[2];  // the rig's neutral, itself unchanged
  EXPECT_EQ(n, (*plain)[2]);
  // Inside jaw_open's support the network's shape; outside, exactly the
  // rig's neutral.
  EXPECT_LT(diff((*kept)[0].topRows(100), (*plain)[0].topRows(100)), 1e-4f);
  EXPECT_EQ((*kept)[0].bottomRows(v - 100), n.bottomRows(v - 100));
  EXPECT_GT(diff((*plain)[0], n), 0.0f);
  // smile keeps nothing: its shape is the rig's neutral.
  EXPECT_EQ((*kept)[1], n);
  // Without "neutral" asked for, it is decoded all the same (not returned).
  auto two = (*m)->GenerateRig({faces()[3], {"jaw_open", "smile"}});
  ASSERT_TRUE(two.ok());
  ASSERT_EQ(two->size(), 2u);
  EXPECT_LT(diff((*two)[0], (*kept)[0]), 1e-4f);
  EXPECT_LT(diff((*two)[1], n), 1e-4f);
  // The test bundle has none: its rig is the network's.
  r.class_support = true;
  auto without = model().GenerateRig(r);
  ASSERT_TRUE(without.ok());
  EXPECT_LT(diff((*without)[0], (*plain)[0]), 1e-5f);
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
  const TransferRequest request{Slice(faces(), 0, 2), StyleFromMesh{faces()[4]},
                                0.8f};
  auto serial = model().Transfer(request);
  ASSERT_TRUE(serial.ok());
  constexpr int kThreads = 4, kCalls = 5;
  std::vector<std::vector<std::vector<Positions>>> results(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < kCalls; ++k) {
        auto r = model().Transfer(request);
        results[t].push_back(r.ok() ? r->faces : std::vector<Positions>{});
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    for (int k = 0; k < kCalls; ++k) {
      ASSERT_EQ(results[t][k].size(), 2u) << t << " " << k;
      for (int i = 0; i < 2; ++i) {
        EXPECT_TRUE(results[t][k][i] == serial->faces[i]) << t << " " << k;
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

TEST_F(FaceModelTest, TransferReturnsTheCodesAndUsesTheNeutral) {
  const std::vector<Positions> in = Slice(faces(), 1, 3);
  const std::vector<float> code = {0.3f, -0.2f, 0.1f, 0.5f};
  auto plain = model().Transfer(TransferRequest{in, StyleFromCode{code}, 0.5f});
  ASSERT_TRUE(plain.ok());
  // The default neutral is the neutral class's code.
  auto with = model().Transfer(
      TransferRequest{in, StyleFromCode{code}, 0.5f,
                      StyleFromCode{IctTestModel().contents.class_styles[0]}});
  ASSERT_TRUE(with.ok()) << with.status();
  ExpectNear(with->faces, plain->faces, 1e-4);
  auto codes = model().Encode(EncodeRequest{in});
  ASSERT_TRUE(codes.ok());
  ASSERT_EQ(with->codes.size(), 2u);
  const auto& neutral = IctTestModel().contents.class_styles[0];
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(with->codes[i].content.size(), 4u);
    ASSERT_EQ(with->codes[i].style.size(), 4u);
    for (int d = 0; d < 4; ++d) {
      EXPECT_NEAR(with->codes[i].content[d], (*codes)[i].content[d], 1e-5);
      EXPECT_NEAR(with->codes[i].style[d],
                  neutral[d] + 0.5f * (code[d] - neutral[d]), 1e-5);
    }
  }
  // A neutral code: s = n + alpha (target - n).
  const std::vector<float> n = {1.0f, 1.0f, -1.0f, 0.0f};
  auto own = model().Transfer(
      TransferRequest{in, StyleFromClass{"smile"}, 0.0f, StyleFromCode{n}});
  ASSERT_TRUE(own.ok());
  ExpectNear(own->faces, DecodeWithStyle(model(), *codes, n), 1e-3);
  // alpha = 1 ignores the neutral, even an invalid one.
  auto ignored = model().Transfer(
      TransferRequest{in, StyleFromCode{code}, 1.0f, StyleFromCode{{1.0f}}});
  ASSERT_TRUE(ignored.ok()) << ignored.status();
  ExpectNear(ignored->faces, DecodeWithStyle(model(), *codes, code), 1e-3);
  ExpectStatus(
      model()
          .Transfer(TransferRequest{in, StyleFromCode{code}, 0.5f,
                                    StyleFromCode{{1.0f}}})
          .status(),
      absl::StatusCode::kInvalidArgument,
      "neutral.code.values: expected 4 floats (model 'test-ict' version 3), "
      "got 1");
  EXPECT_EQ(model()
                .Transfer(TransferRequest{in, StyleFromClass{"nope"}, 1.0f,
                                          NeutralFromClass{}})
                .status()
                .code(),
            absl::StatusCode::kNotFound);
  auto empty = model().Transfer(TransferRequest{{}, StyleFromCode{code}});
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(empty.status().message(),
            "contents: at least one mesh is required");
}

TEST_F(FaceModelTest, InterpolateFromCodesMatchesFromFaces) {
  auto codes = model().Encode(EncodeRequest{{faces()[1], faces()[6]}});
  ASSERT_TRUE(codes.ok());
  const FaceCodes a = (*codes)[0];
  const std::vector<float> t = {0.0f, 0.25f, 1.0f};
  for (InterpolationSpace space :
       {InterpolationSpace::kContent, InterpolationSpace::kStyle,
        InterpolationSpace::kBoth}) {
    auto faces_form = model().Interpolate(
        InterpolateRequest{faces()[1], faces()[6], t, space});
    auto mixed =
        model().Interpolate(InterpolateRequest{a, faces()[6], t, space});
    ASSERT_TRUE(faces_form.ok() && mixed.ok()) << mixed.status();
    ExpectNear(*mixed, *faces_form, 1e-3);
  }
  ExpectStatus(
      model()
          .Interpolate(InterpolateRequest{FaceCodes{{1.0f}, {1.0f}}, faces()[6],
                                          t, InterpolationSpace::kBoth})
          .status(),
      absl::StatusCode::kInvalidArgument,
      "start.codes.content: expected 4 floats (model 'test-ict' "
      "version 3), got 1");
}

TEST_F(FaceModelTest, GenerateRigGivesEveryClassInOrder) {
  auto codes = model().Encode(EncodeRequest{{faces()[3]}});
  ASSERT_TRUE(codes.ok());
  const auto& classes = IctTestModel().contents.class_styles;
  auto all = model().GenerateRig(GenerateRigRequest{faces()[3], {}});
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    ExpectNear({(*all)[k]}, DecodeWithStyle(model(), *codes, classes[k]), 1e-3);
  }
  auto some = model().GenerateRig(
      GenerateRigRequest{faces()[3], {"jaw_open", "neutral"}, 0.5f});
  ASSERT_TRUE(some.ok());
  ASSERT_EQ(some->size(), 2u);
  std::vector<float> half(4);
  for (int d = 0; d < 4; ++d) {
    half[d] = classes[0][d] + 0.5f * (classes[2][d] - classes[0][d]);
  }
  ExpectNear({(*some)[0]}, DecodeWithStyle(model(), *codes, half), 1e-3);
  ExpectNear({(*some)[1]}, DecodeWithStyle(model(), *codes, classes[0]), 1e-3);
  EXPECT_EQ(model()
                .GenerateRig(GenerateRigRequest{faces()[3], {"smile", "frown"}})
                .status()
                .code(),
            absl::StatusCode::kNotFound);
  ExpectStatus(
      model()
          .GenerateRig(GenerateRigRequest{faces()[3], {}, std::nanf("")})
          .status(),
      absl::StatusCode::kInvalidArgument, "alpha must be finite");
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
  auto own = residual.Transfer(TransferRequest{{x}, StyleFromMesh{x}});
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_LE(MaxDiff(own->faces[0], x), 1e-4);
  auto plain_own = model().Transfer(TransferRequest{{x}, StyleFromMesh{x}});
  ASSERT_TRUE(plain_own.ok());
  EXPECT_GT(MaxDiff(plain_own->faces[0], x), 1e-2);

  // Another face's style: x + G(c, s) - G(c, s_x), from the plain model.
  auto plain = model().Transfer(TransferRequest{{x}, StyleFromMesh{other}});
  ASSERT_TRUE(plain.ok());
  const Positions expected = x + (plain->faces[0] - plain_own->faces[0]);
  auto moved = residual.Transfer(TransferRequest{{x, x}, StyleFromMesh{other}});
  ASSERT_TRUE(moved.ok()) << moved.status();
  ExpectNear(moved->faces, {expected, expected}, 1e-3);
  // The codes that made them are the plain model's (to the float rounding
  // of another batch size).
  ASSERT_EQ(moved->codes.size(), 2u);
  ASSERT_EQ(plain->codes.size(), 1u);
  for (const FaceCodes& c : moved->codes) {
    ASSERT_EQ(c.content.size(), 4u);
    ASSERT_EQ(c.style.size(), 4u);
    for (int d = 0; d < 4; ++d) {
      EXPECT_NEAR(c.content[d], plain->codes[0].content[d], 1e-5);
      EXPECT_NEAR(c.style[d], plain->codes[0].style[d], 1e-5);
    }
  }

  // Neutralize and GenerateRig translate the same way.
  auto plain_neutral = model().Neutralize(NeutralizeRequest{{x}});
  auto neutral = residual.Neutralize(NeutralizeRequest{{x}});
  ASSERT_TRUE(plain_neutral.ok() && neutral.ok());
  ExpectNear(*neutral, {x + ((*plain_neutral)[0] - plain_own->faces[0])}, 1e-3);
  auto plain_rig = model().GenerateRig(GenerateRigRequest{x, {}});
  auto rig = residual.GenerateRig(GenerateRigRequest{x, {}});
  ASSERT_TRUE(plain_rig.ok() && rig.ok());
  ASSERT_EQ(rig->size(), plain_rig->size());
  for (size_t k = 0; k < rig->size(); ++k) {
    ExpectNear({(*rig)[k]}, {x + ((*plain_rig)[k] - plain_own->faces[0])},
               1e-3);
  }
  // Decode has no input face: unchanged.
  auto codes = model().Encode(EncodeRequest{{x}});
  ASSERT_TRUE(codes.ok());
  auto d1 = model().Decode(DecodeRequest{*codes});
  auto d2 = residual.Decode(DecodeRequest{*codes});
  ASSERT_TRUE(d1.ok() && d2.ok());
  ExpectNear(*d2, *d1, 1e-5);
}

TEST_F(FaceModelTest, TransferOfAChangeAddsTheSourcesChangeOfStyle) {
  const Positions& x = faces()[1];
  const Positions& src = faces()[4];
  const Positions& src_neutral = faces()[6];
  auto codes = model().Encode(EncodeRequest{{x, src, src_neutral}});
  ASSERT_TRUE(codes.ok());
  // s = s_x + alpha * (s_src - s_src_neutral), then decoded.
  for (float alpha : {1.0f, 0.5f}) {
    std::vector<float> s = (*codes)[0].style;
    for (size_t d = 0; d < s.size(); ++d) {
      s[d] += alpha * ((*codes)[1].style[d] - (*codes)[2].style[d]);
    }
    auto expected =
        model().Decode(DecodeRequest{{FaceCodes{(*codes)[0].content, s}}});
    auto got = model().Transfer(
        TransferRequest{{x, x}, Change(src, src_neutral), alpha});
    ASSERT_TRUE(expected.ok() && got.ok()) << got.status();
    ExpectNear(got->faces, {(*expected)[0], (*expected)[0]}, 1e-3);
    // The codes that made them: x's content, the shifted style.
    ASSERT_EQ(got->codes.size(), 2u);
    for (const FaceCodes& c : got->codes) {
      ASSERT_EQ(c.content.size(), 4u);
      ASSERT_EQ(c.style.size(), 4u);
      for (int d = 0; d < 4; ++d) {
        EXPECT_NEAR(c.content[d], (*codes)[0].content[d], 1e-5);
        EXPECT_NEAR(c.style[d], s[d], 1e-5);
      }
    }
  }
  // Transfer's neutral is not used, even an invalid one with alpha != 1.
  auto unused = model().Transfer(TransferRequest{
      {x}, Change(src, src_neutral), 0.5f, StyleFromCode{{1.0f}}});
  ASSERT_TRUE(unused.ok()) << unused.status();
  // No change of style: the face's own reconstruction (residual: itself).
  auto same = model().Transfer(TransferRequest{{x}, Change(src, src)});
  auto own = model().Transfer(TransferRequest{{x}, StyleFromMesh{x}});
  ASSERT_TRUE(same.ok() && own.ok());
  ExpectNear(same->faces, own->faces, 1e-3);
  BundleContents contents = IctTestModel().contents;
  contents.architecture.residual = true;
  auto residual = FaceModel::Create(contents);
  ASSERT_TRUE(residual.ok());
  auto kept = (*residual)->Transfer(TransferRequest{{x}, Change(src, src)});
  ASSERT_TRUE(kept.ok());
  EXPECT_LE(MaxDiff(kept->faces[0], x), 1e-4);
  // Bad inputs name what is wrong.
  const Positions short_face = x.topRows(100);
  auto bad = model().Transfer(TransferRequest{{x}, Change(src, short_face)});
  ExpectStatus(bad.status(), absl::StatusCode::kInvalidArgument,
               "style.change.neutral: 100 vertices");
  ExpectStatus(
      model()
          .Transfer(TransferRequest{{x}, Change(src, src), std::nanf("")})
          .status(),
      absl::StatusCode::kInvalidArgument, "alpha must be finite");
  auto none = model().Transfer(TransferRequest{{}, Change(src, src_neutral)});
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(none.status().message(), "contents: at least one mesh is required");
}

TEST_F(FaceModelTest, TransferOfAChangeKeepsTheSourcesSupport) {
  const Positions& x = faces()[1];
  const Positions& src_neutral = faces()[6];
  // A source that moves only its first 500 vertices: by 1 mm, and the next
  // 100 by 0.05 mm.
  Positions src = src_neutral;
  src.topRows(500).col(2).array() += 1.0f;
  src.middleRows(500, 100).col(2).array() += 0.05f;
  const float tau = 0.2f;
  auto plain = model().Transfer(TransferRequest{{x}, Change(src, src_neutral)});
  auto kept =
      model().Transfer(TransferRequest{{x}, Change(src, src_neutral, tau)});
  ASSERT_TRUE(plain.ok() && kept.ok()) << kept.status();
  const Positions& p = plain->faces[0];
  const Positions& k = kept->faces[0];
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
  // StyleFromChange's default support is kDefaultSupportMm (= tau).
  ASSERT_EQ(kDefaultSupportMm, tau);
  auto by_default =
      model().Transfer(TransferRequest{{x}, StyleFromChange{src, src_neutral}});
  ASSERT_TRUE(by_default.ok()) << by_default.status();
  EXPECT_TRUE(by_default->faces[0] == k);
  for (float bad : {-0.1f, std::nanf(""), INFINITY}) {
    auto status =
        model().Transfer(TransferRequest{{x}, Change(src, src_neutral, bad)});
    ExpectStatus(status.status(), absl::StatusCode::kInvalidArgument,
                 "style.change.support_mm must be finite and >= 0");
  }
}

}  // namespace
}  // namespace facetune

namespace facetune {
namespace {

// The support rule adapts to a noisy source: still vertices that moved by
// the noise of two scans keep little of the change; a clean source keeps
// support_mm as its threshold.
TEST(KeepSourceSupportTest, ThresholdRisesWithTheSourcesNoise) {
  const int64_t v = 1000;
  const Positions x = Positions::Zero(v, 3);
  const Positions y = Positions::Constant(v, 3, 1.0f);
  const Positions neutral = Positions::Zero(v, 3);
  Positions clean = Positions::Zero(v, 3);
  clean.topRows(100).col(0).setConstant(5.0f);  // 10% of the face moves 5 mm
  Eigen::ArrayXf moved = (clean - neutral).rowwise().norm().array();
  EXPECT_EQ(SourceNoiseMm(moved), 0.0f);
  const Positions a = KeepSourceSupport(x, y, clean, neutral, 0.2f);
  EXPECT_FLOAT_EQ(a(0, 0), 1.0f);    // moving: keeps the whole change
  EXPECT_FLOAT_EQ(a(500, 0), 0.0f);  // still: none
  // The same with 0.3 mm of noise on every vertex (a deterministic pattern).
  Positions noisy = clean;
  for (int64_t i = 0; i < v; ++i) noisy(i, 1) += 0.25f + 0.1f * (i % 3);
  moved = (noisy - neutral).rowwise().norm().array();
  EXPECT_NEAR(SourceNoiseMm(moved), kSupportNoiseFactor * 0.25f, 1e-4);
  const Positions b = KeepSourceSupport(x, y, noisy, neutral, 0.2f);
  EXPECT_FLOAT_EQ(b(0, 0), 1.0f);
  // Fixed at 0.2 mm the noise alone would keep all of it (0.25 / 0.2 > 1).
  EXPECT_LT(b(501, 0), 0.2f);
}

}  // namespace
}  // namespace facetune
