// server/wire.h: every request message mapped, oneofs included, to
// FaceModel's request struct; wire errors naming the field; outputs.
#include "server/wire.h"

#include <cmath>
#include <cstring>
#include <memory>
#include <string>

#include "core/mesh/draco_codec.h"
#include "core/util/limits.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"

namespace facetune::server {
namespace {

using ::facetune::testing::IctTestModel;
using ::testing::HasSubstr;

std::string Wire(const Positions& p, int bits = 0) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.position_bits = bits;  // 0: raw float32, decoded exactly
  auto bytes = EncodeDraco(m, o);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : std::string();
}

void SetMesh(const Positions& p, v1::Mesh* m) { m->set_draco(Wire(p)); }

class WireTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto model = FaceModel::Create(IctTestModel().contents);
    ASSERT_TRUE(model.ok()) << model.status();
    loaded_ = new LoadedModel;
    loaded_->name = "ict";
    loaded_->version = 3;
    loaded_->model = *model;
  }
  static const LoadedModel& m() { return *loaded_; }
  static const Positions& face(int i) { return IctTestModel().faces[i]; }
  CallContext& call() { return call_; }

  static LoadedModel* loaded_;
  NoTelemetry telemetry_;
  CallContext call_{&telemetry_, "Test", kMaxMeshBytes};
};
LoadedModel* WireTest::loaded_ = nullptr;

TEST_F(WireTest, ParseTransferMapsEveryStyleAndTheNeutral) {
  v1::TransferRequest req;
  SetMesh(face(1), req.add_contents());
  SetMesh(face(2), req.add_contents());
  SetMesh(face(5), req.mutable_style()->mutable_mesh());
  auto r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->contents.size(), 2u);
  EXPECT_EQ(r->contents[1], face(2));
  ASSERT_TRUE(std::holds_alternative<StyleFromMesh>(r->style));
  EXPECT_EQ(std::get<StyleFromMesh>(r->style).face, face(5));
  EXPECT_EQ(r->alpha, 1.0f);  // unset: 1
  EXPECT_TRUE(std::holds_alternative<NeutralFromClass>(r->neutral));
  EXPECT_EQ(call().bytes_in,
            static_cast<int64_t>(req.contents(0).draco().size() +
                                 req.contents(1).draco().size() +
                                 req.style().mesh().draco().size()));

  req.mutable_style()->mutable_code()->add_values(0.5f);
  req.mutable_style()->mutable_code()->add_values(-1.0f);
  req.set_alpha(0.25f);
  req.mutable_neutral()->mutable_code()->add_values(2.0f);
  r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(std::get<StyleFromCode>(r->style).code,
            (std::vector<float>{0.5f, -1.0f}));
  EXPECT_EQ(r->alpha, 0.25f);
  EXPECT_EQ(std::get<StyleFromCode>(r->neutral).code,
            (std::vector<float>{2.0f}));

  req.mutable_style()->set_expression("smile");
  SetMesh(face(0), req.mutable_neutral()->mutable_face());
  r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(std::get<StyleFromClass>(r->style).expression, "smile");
  EXPECT_EQ(std::get<StyleFromMesh>(r->neutral).face, face(0));

  v1::StyleChange* change = req.mutable_style()->mutable_change();
  SetMesh(face(3), change->mutable_face());
  SetMesh(face(4), change->mutable_neutral());
  r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  const auto& c = std::get<StyleFromChange>(r->style);
  EXPECT_EQ(c.face, face(3));
  EXPECT_EQ(c.neutral, face(4));
  EXPECT_EQ(c.support_mm, kDefaultSupportMm);  // unset: the default
  change->set_support_mm(0.0f);
  r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(std::get<StyleFromChange>(r->style).support_mm, 0.0f);
}

TEST_F(WireTest, ParseTransferDoesNotDecodeAnUnusedNeutral) {
  v1::TransferRequest req;
  SetMesh(face(1), req.add_contents());
  req.mutable_style()->set_expression("smile");
  req.mutable_neutral()->mutable_face()->set_draco("not draco");
  auto r = ParseTransfer(m(), req, call());  // alpha 1: not used
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(std::holds_alternative<NeutralFromClass>(r->neutral));
  req.set_alpha(0.5f);
  r = ParseTransfer(m(), req, call());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("neutral.face: "));
}

TEST_F(WireTest, ParseErrorsNameTheFieldAndTheTopologyOnce) {
  v1::TransferRequest req;
  SetMesh(face(1), req.add_contents());
  auto r = ParseTransfer(m(), req, call());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("style is required"));

  req.mutable_style()->set_expression("smile");
  req.add_contents()->set_draco("definitely not draco");
  r = ParseTransfer(m(), req, call());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string msg(r.status().message());
  EXPECT_THAT(msg, HasSubstr("contents[1]: "));
  const std::string topology = m().model->topology_name();
  EXPECT_THAT(msg, HasSubstr(topology));
  EXPECT_EQ(msg.find(topology), msg.rfind(topology)) << msg;

  req.mutable_contents(1)->set_draco(Wire(face(1).topRows(100)));
  r = ParseTransfer(m(), req, call());
  EXPECT_THAT(r.status().message(), HasSubstr("contents[1]: "));
  EXPECT_THAT(r.status().message(), HasSubstr("100 vertices"));

  req.mutable_contents(1)->clear_draco();
  r = ParseTransfer(m(), req, call());
  EXPECT_THAT(r.status().message(),
              HasSubstr("contents[1]: empty Draco bytes; expected a mesh of "
                        "the template of model 'test-ict' version 3"));

  // Values are FaceModel's to check: a non-finite coordinate in valid
  // Draco bytes (raw float32, no trailer, one coordinate patched) is passed
  // on, and FaceModel names it.
  Mesh mesh;
  mesh.positions = face(1);
  DracoEncodeOptions raw;
  raw.method = DracoMethod::kPositionsOnly;
  raw.position_bits = 0;
  raw.checksum = false;
  auto bytes = EncodeDraco(mesh, raw);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  const size_t at = bytes->find(
      std::string(reinterpret_cast<const char*>(&mesh.positions(4, 0)), 12));
  ASSERT_NE(at, std::string::npos);
  const float nan = std::nanf("");
  std::memcpy(bytes->data() + at + 8, &nan, 4);
  req.mutable_contents(1)->set_draco(*bytes);
  r = ParseTransfer(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(std::isnan(r->contents[1](4, 2)));
  auto out = m().model->Transfer(*r);
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(),
              HasSubstr("contents[1]: vertex 4 has a non-finite coordinate"));
}

TEST_F(WireTest, ParseEncodeDecodeAndNeutralize) {
  v1::EncodeRequest enc;
  SetMesh(face(2), enc.add_meshes());
  auto e = ParseEncode(m(), enc, call());
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_EQ(e->meshes.size(), 1u);
  EXPECT_EQ(e->meshes[0], face(2));
  enc.add_meshes()->set_draco("x");
  EXPECT_THAT(ParseEncode(m(), enc, call()).status().message(),
              HasSubstr("meshes[1]: "));

  v1::DecodeRequest dec;
  v1::Codes* c = dec.add_codes();
  c->add_content(1.0f);
  c->add_style(2.0f);
  c->add_style(3.0f);
  const DecodeRequest d = ParseDecode(dec);
  ASSERT_EQ(d.codes.size(), 1u);
  EXPECT_EQ(d.codes[0].content, (std::vector<float>{1.0f}));
  EXPECT_EQ(d.codes[0].style, (std::vector<float>{2.0f, 3.0f}));

  v1::NeutralizeRequest neu;
  SetMesh(face(3), neu.add_meshes());
  auto n = ParseNeutralize(m(), neu, call());
  ASSERT_TRUE(n.ok()) << n.status();
  EXPECT_TRUE(std::holds_alternative<NeutralFromClass>(n->neutral));
  SetMesh(face(0), neu.mutable_neutral()->mutable_face());
  n = ParseNeutralize(m(), neu, call());
  ASSERT_TRUE(n.ok()) << n.status();
  EXPECT_EQ(std::get<StyleFromMesh>(n->neutral).face, face(0));
}

TEST_F(WireTest, ParseInterpolateMapsEndpointsTAndSpace) {
  v1::InterpolateRequest req;
  req.set_space(v1::INTERPOLATION_SPACE_STYLE);
  SetMesh(face(1), req.mutable_start()->mutable_mesh());
  req.mutable_end()->mutable_codes()->add_content(1.0f);
  req.mutable_end()->mutable_codes()->add_style(2.0f);
  req.add_t(0.0f);
  req.add_t(1.5f);
  auto r = ParseInterpolate(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->space, InterpolationSpace::kStyle);
  EXPECT_EQ(std::get<Positions>(r->start), face(1));
  EXPECT_EQ(std::get<FaceCodes>(r->end).style, (std::vector<float>{2.0f}));
  EXPECT_EQ(r->t, (std::vector<float>{0.0f, 1.5f}));

  req.set_space(v1::INTERPOLATION_SPACE_UNSPECIFIED);
  EXPECT_THAT(ParseInterpolate(m(), req, call()).status().message(),
              HasSubstr("space must be"));
  req.set_space(v1::INTERPOLATION_SPACE_BOTH);
  req.clear_end();
  EXPECT_THAT(ParseInterpolate(m(), req, call()).status().message(),
              HasSubstr("end is required: set end.mesh or end.codes"));
  req.mutable_end()->mutable_mesh()->set_draco("x");
  EXPECT_THAT(ParseInterpolate(m(), req, call()).status().message(),
              HasSubstr("end.mesh: "));
}

TEST_F(WireTest, ParseGenerateRig) {
  v1::GenerateRigRequest req;
  EXPECT_THAT(ParseGenerateRig(m(), req, call()).status().message(),
              HasSubstr("face is required"));
  SetMesh(face(2), req.mutable_face());
  req.add_expressions("jaw_open");
  req.set_alpha(0.5f);
  req.mutable_neutral()->mutable_code()->add_values(1.0f);
  auto r = ParseGenerateRig(m(), req, call());
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->face, face(2));
  EXPECT_EQ(r->expressions, (std::vector<std::string>{"jaw_open"}));
  EXPECT_EQ(r->alpha, 0.5f);
  EXPECT_EQ(std::get<StyleFromCode>(r->neutral).code,
            (std::vector<float>{1.0f}));
}

TEST_F(WireTest, OutputOptionsAndEncodedOutputs) {
  v1::OutputOptions o;
  auto e = ParseOutputOptions(o);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->position_bits, 15);
  EXPECT_EQ(e->method, DracoMethod::kPositionsOnly);
  o.set_full_mesh(true);
  o.set_position_bits(0);
  e = ParseOutputOptions(o);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->method, DracoMethod::kSequential);
  o.set_position_bits(31);
  EXPECT_THAT(ParseOutputOptions(o).status().message(),
              HasSubstr("output.position_bits must be in 0..30"));

  google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
  DracoEncodeOptions raw;
  raw.method = DracoMethod::kPositionsOnly;
  raw.position_bits = 0;
  ASSERT_TRUE(EncodeMeshes(m(), {face(1), face(2)}, raw, &meshes, call()).ok());
  ASSERT_EQ(meshes.size(), 2);
  auto back = DecodeDracoPositionsWithTopology(meshes[1].draco(),
                                               m().model->template_mesh());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, face(2));
  EXPECT_EQ(call().bytes_out, static_cast<int64_t>(meshes[0].draco().size() +
                                                   meshes[1].draco().size()));

  google::protobuf::RepeatedPtrField<v1::Codes> codes;
  AppendCodes({FaceCodes{{1, 2}, {3}}, FaceCodes{{4}, {5, 6}}}, &codes);
  ASSERT_EQ(codes.size(), 2);
  EXPECT_EQ(codes[0].content_size(), 2);
  EXPECT_EQ(codes[1].style(1), 6.0f);
}

}  // namespace
}  // namespace facetune::server
