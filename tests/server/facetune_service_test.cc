// facetune.v1.FaceTune over real gRPC (loopback TCP, port 0) against the real
// service and a real model bundle (tests/core/model's IctTestModel).
#include "server/facetune_service.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_rig.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/model_repository.h"
#include "server/server.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::StartTestServerOrDie;
using ::facetune::server::testing::TestServer;
using ::facetune::server::testing::TestServerOptions;
using ::facetune::testing::IctTestModel;
using ::testing::HasSubstr;

const std::vector<Positions>& Faces() { return IctTestModel().faces; }

std::string Wire(const Positions& p, int bits = 15) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.position_bits = bits;
  auto bytes = EncodeDraco(m, o);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : std::string();
}

v1::Mesh WireMesh(const Positions& p) {
  v1::Mesh m;
  m.set_draco(Wire(p));
  return m;
}

double MaxDiff(const Positions& a, const Positions& b) {
  if (a.rows() != b.rows()) return std::numeric_limits<double>::infinity();
  return (a - b).cwiseAbs().maxCoeff();
}

bool WaitUntil(const std::function<bool()>& f) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!f()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

// The test server's options: a health port, `service`, ict versions 1 and 3
// unless `with_models` is false, and `max_message_bytes` when positive.
TestServerOptions HarnessOptions(const FaceTuneServiceOptions& service,
                                 bool with_models, int max_message_bytes) {
  TestServerOptions o;
  if (!with_models) o.versions.clear();
  o.server.health_address = "127.0.0.1:0";
  o.server.service = service;
  if (max_message_bytes > 0) o.server.max_message_bytes = max_message_bytes;
  return o;
}

// One repository + server + client, and a channel to the health port.
struct Harness : TestServer {
  explicit Harness(FaceTuneServiceOptions service = {}, bool with_models = true,
                   int max_message_bytes = 0)
      : TestServer(StartTestServerOrDie(
            HarnessOptions(service, with_models, max_message_bytes))) {
    health_channel =
        grpc::CreateChannel(absl::StrCat("127.0.0.1:", server->health_port()),
                            grpc::InsecureChannelCredentials());
  }
  std::shared_ptr<const FaceModel> Model(int64_t version = 3) const {
    auto m = repo->Get("ict", version);
    EXPECT_TRUE(m.ok());
    return (*m)->model;
  }

  std::shared_ptr<grpc::Channel> health_channel;
};

class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { h_ = new Harness(); }
  static void TearDownTestSuite() {
    delete h_;
    h_ = nullptr;
  }
  static v1::FaceTune::Stub& stub() { return *h_->stub; }
  static const FaceModel& model() { return *h_->Model(); }
  static const Mesh& tmpl() { return model().template_mesh(); }

  static std::unique_ptr<grpc::ClientContext> Ctx() {
    auto c = std::make_unique<grpc::ClientContext>();
    c->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::seconds(60));
    return c;
  }
  // What the server sees of a face sent at 15 bits.
  static Positions Received(const Positions& p) {
    auto m = DecodeDracoWithTopology(Wire(p), tmpl());
    EXPECT_TRUE(m.ok()) << m.status();
    return m->positions;
  }
  static Positions Positions_(const v1::Mesh& m) {
    auto d = DecodeDracoWithTopology(m.draco(), tmpl());
    EXPECT_TRUE(d.ok()) << d.status();
    return d.ok() ? d->positions : Positions();
  }
  static void SetModel(v1::ModelRef* ref, int64_t version = 0) {
    ref->set_name("ict");
    ref->set_version(version);
  }
  static Harness* h_;
};
Harness* ServiceTest::h_ = nullptr;

#define EXPECT_CODE(status, code_, substring)                                  \
  do {                                                                         \
    const grpc::Status _s = (status);                                          \
    EXPECT_EQ(_s.error_code(), grpc::StatusCode::code_) << _s.error_message(); \
    EXPECT_THAT(_s.error_message(), HasSubstr(substring));                     \
  } while (0)

// 15-bit output quantization over a ~200 mm face: ~0.005 mm.
constexpr double kWireMm = 0.02;

TEST_F(ServiceTest, ListModelsNewestFirst) {
  v1::ListModelsResponse r;
  ASSERT_TRUE(stub().ListModels(Ctx().get(), {}, &r).ok());
  ASSERT_EQ(r.models_size(), 2);
  EXPECT_EQ(r.models(0).model().name(), "ict");
  EXPECT_EQ(r.models(0).model().version(), 3);
  EXPECT_EQ(r.models(1).model().version(), 1);
  const v1::ModelInfo& i = r.models(0);
  ASSERT_EQ(i.expressions_size(), 3);
  EXPECT_EQ(i.expressions(0), "neutral");
  EXPECT_EQ(i.expressions(1), "smile");
  EXPECT_EQ(i.content_size(), 4);
  EXPECT_EQ(i.style_size(), 4);
  EXPECT_EQ(i.vertex_count(), 6706);
  EXPECT_EQ(i.face_count(), tmpl().num_faces());
  EXPECT_EQ(i.units(), "mm");
}

TEST_F(ServiceTest, GetModel) {
  v1::GetModelRequest req;
  SetModel(req.mutable_model());
  v1::GetModelResponse r;
  ASSERT_TRUE(stub().GetModel(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.info().model().version(), 3);
  // The test bundle decodes plainly (no residual translation).
  EXPECT_EQ(r.info().metadata().at("translation"), "decode");
  auto t = DecodeDraco(r.template_mesh().draco());
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->num_vertices(), 6706);
  // Edgebreaker returns the triangles in canonical order: the same set.
  EXPECT_EQ(t->num_faces(), tmpl().num_faces());
  EXPECT_TRUE(DecodeDracoWithTopology(r.template_mesh().draco(), tmpl()).ok());
  EXPECT_LE(MaxDiff(t->positions, tmpl().positions), kWireMm);

  req.set_omit_template(true);
  req.mutable_model()->set_version(1);
  r.Clear();
  ASSERT_TRUE(stub().GetModel(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.info().model().version(), 1);
  EXPECT_TRUE(r.template_mesh().draco().empty());

  req.mutable_model()->set_version(9);
  EXPECT_CODE(stub().GetModel(Ctx().get(), req, &r), NOT_FOUND,
              "model 'ict' has no version 9; loaded versions: 1, 3");
  req.mutable_model()->set_name("nope");
  req.mutable_model()->set_version(0);
  EXPECT_CODE(stub().GetModel(Ctx().get(), req, &r), NOT_FOUND,
              "unknown model 'nope'; loaded: ict");
  req.mutable_model()->set_name("");
  EXPECT_CODE(stub().GetModel(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "model.name is required");
}

TEST_F(ServiceTest, EncodeMatchesTheModel) {
  v1::EncodeRequest req;
  SetModel(req.mutable_model());
  *req.add_meshes() = WireMesh(Faces()[1]);
  *req.add_meshes() = WireMesh(Faces()[2]);
  v1::EncodeResponse r;
  ASSERT_TRUE(stub().Encode(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.model().name(), "ict");
  EXPECT_EQ(r.model().version(), 3);
  auto want = model().Encode({{Received(Faces()[1]), Received(Faces()[2])}});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(r.codes_size(), 2);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(r.codes(i).content_size(), 4);
    ASSERT_EQ(r.codes(i).style_size(), 4);
    for (int d = 0; d < 4; ++d) {
      EXPECT_FLOAT_EQ(r.codes(i).content(d), (*want)[i].content[d]);
      EXPECT_FLOAT_EQ(r.codes(i).style(d), (*want)[i].style[d]);
    }
  }
}

TEST_F(ServiceTest, DecodeWithOutputOptions) {
  auto codes = model().Encode({{Faces()[3]}});
  ASSERT_TRUE(codes.ok());
  auto want = model().Decode({*codes});
  ASSERT_TRUE(want.ok());
  v1::DecodeRequest req;
  SetModel(req.mutable_model(), 3);
  v1::Codes* c = req.add_codes();
  c->mutable_content()->Add((*codes)[0].content.begin(),
                            (*codes)[0].content.end());
  c->mutable_style()->Add((*codes)[0].style.begin(), (*codes)[0].style.end());
  v1::DecodeResponse r;
  ASSERT_TRUE(stub().Decode(Ctx().get(), req, &r).ok());
  ASSERT_EQ(r.meshes_size(), 1);
  EXPECT_LE(MaxDiff(Positions_(r.meshes(0)), (*want)[0]), kWireMm);
  // Positions only by default: no triangles in the bytes.
  auto bare = DecodeDraco(r.meshes(0).draco());
  ASSERT_TRUE(bare.ok());
  EXPECT_EQ(bare->num_faces(), 0);
  // Fixed-width by default (2 bytes per coordinate at 15 bits); compact
  // entropy-codes the same quantized values into fewer bytes.
  const size_t fixed_bytes = r.meshes(0).draco().size();
  EXPECT_GE(fixed_bytes, tmpl().num_vertices() * 6u);
  req.mutable_output()->set_compact(true);
  v1::DecodeResponse compact;
  ASSERT_TRUE(stub().Decode(Ctx().get(), req, &compact).ok());
  EXPECT_LT(compact.meshes(0).draco().size(), fixed_bytes * 4 / 5);
  EXPECT_EQ(Positions_(compact.meshes(0)), Positions_(r.meshes(0)));
  req.mutable_output()->set_compact(false);

  // Raw float32: lossless, so the only difference left is float rounding
  // between the server's decode and this one (a last-bit difference was
  // seen: ~8e-6 mm at ~100 mm), far below the 15-bit wire error.
  const double quantized = MaxDiff(Positions_(r.meshes(0)), (*want)[0]);
  req.mutable_output()->set_position_bits(0);
  r.Clear();
  ASSERT_TRUE(stub().Decode(Ctx().get(), req, &r).ok());
  const double raw = MaxDiff(Positions_(r.meshes(0)), (*want)[0]);
  EXPECT_LE(raw, 1e-4);
  EXPECT_LT(raw, quantized);

  // A full mesh: self-contained, the template's triangles.
  req.mutable_output()->set_position_bits(14);
  req.mutable_output()->set_full_mesh(true);
  r.Clear();
  ASSERT_TRUE(stub().Decode(Ctx().get(), req, &r).ok());
  auto full = DecodeDraco(r.meshes(0).draco());
  ASSERT_TRUE(full.ok()) << full.status();
  EXPECT_EQ(full->num_faces(), tmpl().num_faces());
  EXPECT_TRUE(DecodeDracoWithTopology(r.meshes(0).draco(), tmpl()).ok());
  EXPECT_LE(MaxDiff(full->positions, (*want)[0]), 2 * kWireMm);

  req.mutable_output()->set_position_bits(31);
  EXPECT_CODE(stub().Decode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "output.position_bits must be in 0..30");
}

TEST_F(ServiceTest, DecodeRejectsBadCodes) {
  v1::DecodeRequest req;
  SetModel(req.mutable_model());
  v1::DecodeResponse r;
  EXPECT_CODE(stub().Decode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "codes: at least one code is required");
  v1::Codes* c = req.add_codes();
  for (float x : {0.1f, 0.2f, 0.3f, 0.4f}) c->add_content(x), c->add_style(x);
  v1::Codes* bad = req.add_codes();
  *bad = *c;
  bad->mutable_content()->RemoveLast();
  EXPECT_CODE(stub().Decode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "codes[1].content: expected 4 floats (model 'ict' version 3), "
              "got 3");
  bad->add_content(std::nanf(""));
  EXPECT_CODE(stub().Decode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "codes[1].content[3] is not finite");
  bad->set_content(3, 0.0f);
  bad->set_style(0, std::numeric_limits<float>::infinity());
  EXPECT_CODE(stub().Decode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "codes[1].style[0] is not finite");
}

TEST_F(ServiceTest, TransferEveryStyleSource) {
  const std::vector<Positions> in = {Received(Faces()[1]),
                                     Received(Faces()[2])};
  v1::TransferRequest req;
  SetModel(req.mutable_model());
  *req.add_contents() = WireMesh(Faces()[1]);
  *req.add_contents() = WireMesh(Faces()[2]);
  req.mutable_style()->set_expression("smile");
  req.set_return_codes(true);
  v1::TransferResponse r;
  ASSERT_TRUE(stub().Transfer(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.model().version(), 3);
  auto want = model().Transfer({in, StyleFromClass{"smile"}});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(r.meshes_size(), 2);
  ASSERT_EQ(r.codes_size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LE(MaxDiff(Positions_(r.meshes(i)), want->faces[i]), kWireMm);
    for (int d = 0; d < 4; ++d) {
      EXPECT_FLOAT_EQ(r.codes(i).style(d), want->codes[i].style[d]);
      EXPECT_FLOAT_EQ(r.codes(i).content(d), want->codes[i].content[d]);
    }
  }

  // A style face at half intensity against a neutral code.
  req.set_return_codes(false);
  *req.mutable_style()->mutable_mesh() = WireMesh(Faces()[5]);
  req.set_alpha(0.5f);
  const std::vector<float> n = {0.5f, -0.5f, 0.25f, 0.0f};
  req.mutable_neutral()->mutable_code()->mutable_values()->Add(n.begin(),
                                                               n.end());
  r.Clear();
  ASSERT_TRUE(stub().Transfer(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.codes_size(), 0);
  want = model().Transfer(
      {in, StyleFromMesh{Received(Faces()[5])}, 0.5f, StyleFromCode{n}});
  ASSERT_TRUE(want.ok());
  EXPECT_LE(MaxDiff(Positions_(r.meshes(1)), want->faces[1]), kWireMm);

  // A style code with a neutral face.
  const std::vector<float> s = {1.0f, 0.0f, -1.0f, 0.5f};
  req.mutable_style()->mutable_code()->mutable_values()->Add(s.begin(),
                                                             s.end());
  *req.mutable_neutral()->mutable_face() = WireMesh(Faces()[0]);
  r.Clear();
  ASSERT_TRUE(stub().Transfer(Ctx().get(), req, &r).ok());
  want = model().Transfer(
      {in, StyleFromCode{s}, 0.5f, StyleFromMesh{Received(Faces()[0])}});
  ASSERT_TRUE(want.ok());
  EXPECT_LE(MaxDiff(Positions_(r.meshes(0)), want->faces[0]), kWireMm);
}

TEST_F(ServiceTest, TransferAChangeKeepsTheSourcesSupport) {
  const std::vector<Positions> in = {Received(Faces()[1])};
  const Positions neutral = Received(Faces()[6]);
  // A source whose expression moves only its first 500 vertices.
  Positions face = neutral;
  face.topRows(500).col(2).array() += 2.0f;
  face = Received(face);
  v1::TransferRequest req;
  SetModel(req.mutable_model());
  *req.add_contents() = WireMesh(Faces()[1]);
  v1::StyleChange* change = req.mutable_style()->mutable_change();
  *change->mutable_face() = WireMesh(face);
  *change->mutable_neutral() = WireMesh(neutral);
  req.set_alpha(0.5f);
  req.set_return_codes(true);
  v1::TransferResponse r;
  ASSERT_TRUE(stub().Transfer(Ctx().get(), req, &r).ok());
  // Unset support_mm: the default.
  auto want = model().Transfer(
      {in, StyleFromChange{face, neutral, kDefaultSupportMm}, 0.5f});
  ASSERT_TRUE(want.ok()) << want.status();
  ASSERT_EQ(r.meshes_size(), 1);
  const Positions got = Positions_(r.meshes(0));
  EXPECT_LE(MaxDiff(got, want->faces[0]), kWireMm);
  ASSERT_EQ(r.codes_size(), 1);
  EXPECT_FLOAT_EQ(r.codes(0).style(0), want->codes[0].style[0]);
  // What the source left still stays where the content face has it.
  const int64_t rest = in[0].rows() - 500;
  EXPECT_LE(MaxDiff(got.bottomRows(rest), in[0].bottomRows(rest)), kWireMm);
  EXPECT_GT(MaxDiff(got.topRows(500), in[0].topRows(500)), 10 * kWireMm);
  // support_mm 0 turns it off: the far vertices move too.
  change->set_support_mm(0.0f);
  r.Clear();
  ASSERT_TRUE(stub().Transfer(Ctx().get(), req, &r).ok());
  EXPECT_GT(
      MaxDiff(Positions_(r.meshes(0)).bottomRows(rest), in[0].bottomRows(rest)),
      10 * kWireMm);
  // Errors name the field.
  change->set_support_mm(-1.0f);
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "support_mm must be finite and >= 0");
  change->set_support_mm(0.2f);
  change->mutable_neutral()->set_draco("not draco");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "style.change.neutral");
  change->clear_neutral();
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "style.change.neutral");
}

TEST_F(ServiceTest, TransferErrors) {
  v1::TransferRequest req;
  SetModel(req.mutable_model());
  v1::TransferResponse r;
  req.mutable_style()->set_expression("smile");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "contents: at least one mesh is required");

  *req.add_contents() = WireMesh(Faces()[1]);
  req.add_contents()->set_draco("definitely not draco");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "contents[1]: ");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "the template of model 'ict' version 3: 6706 vertices");

  // Wrong vertex count.
  Positions small = Faces()[1].topRows(100);
  req.mutable_contents(1)->set_draco(Wire(small));
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "contents[1]: ");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "6706 vertices");

  // Flipped bit: checksum mismatch.
  std::string flipped = Wire(Faces()[1]);
  flipped[flipped.size() / 2] ^= 0x10;
  req.mutable_contents(1)->set_draco(flipped);
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "contents[1]: ");

  // Empty bytes.
  req.mutable_contents(1)->clear_draco();
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "contents[1]: empty Draco bytes; expected a mesh of the "
              "template of model 'ict' version 3");

  req.mutable_contents(1)->set_draco(Wire(Faces()[2]));
  req.mutable_style()->set_expression("frown");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), NOT_FOUND,
              "unknown expression \"frown\"");
  req.clear_style();
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "style is required");
  req.mutable_style()->mutable_code()->add_values(1.0f);
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "style.code.values: expected 4 floats");
  req.mutable_style()->set_expression("smile");
  req.set_alpha(std::nanf(""));
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "alpha must be finite");
  req.set_alpha(0.5f);
  req.mutable_neutral()->mutable_code()->add_values(1.0f);
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "neutral.code.values: expected 4 floats");
  req.clear_neutral();
  req.mutable_model()->set_version(2);
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), NOT_FOUND,
              "model 'ict' has no version 2");
  req.mutable_model()->set_name("other");
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), NOT_FOUND,
              "unknown model 'other'");
  req.clear_model();
  EXPECT_CODE(stub().Transfer(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "model.name is required");
}

TEST_F(ServiceTest, NonFiniteCoordinatesAreInvalid) {
  // A raw float32 point cloud with vertex 7's x patched to NaN (no trailer,
  // so the patch is not a checksum error).
  const Positions& p = Faces()[1];
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.position_bits = 0;
  o.checksum = false;
  auto bytes = EncodeDraco(m, o);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  const size_t at =
      bytes->find(std::string(reinterpret_cast<const char*>(&p(7, 0)), 12));
  ASSERT_NE(at, std::string::npos);
  const float nan = std::nanf("");
  std::memcpy(bytes->data() + at, &nan, 4);
  v1::EncodeRequest req;
  SetModel(req.mutable_model());
  req.add_meshes()->set_draco(*bytes);
  v1::EncodeResponse r;
  EXPECT_CODE(stub().Encode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "meshes[0]: ");
  EXPECT_CODE(stub().Encode(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "non-finite");
}

TEST_F(ServiceTest, Neutralize) {
  const std::vector<Positions> in = {Received(Faces()[4])};
  v1::NeutralizeRequest req;
  SetModel(req.mutable_model());
  *req.add_meshes() = WireMesh(Faces()[4]);
  v1::NeutralizeResponse r;
  ASSERT_TRUE(stub().Neutralize(Ctx().get(), req, &r).ok());
  auto want = model().Neutralize({in});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(r.meshes_size(), 1);
  EXPECT_LE(MaxDiff(Positions_(r.meshes(0)), (*want)[0]), kWireMm);

  *req.mutable_neutral()->mutable_face() = WireMesh(Faces()[0]);
  r.Clear();
  ASSERT_TRUE(stub().Neutralize(Ctx().get(), req, &r).ok());
  want = model().Neutralize({in, StyleFromMesh{Received(Faces()[0])}});
  ASSERT_TRUE(want.ok());
  EXPECT_LE(MaxDiff(Positions_(r.meshes(0)), (*want)[0]), kWireMm);

  req.mutable_neutral()->mutable_face()->set_draco("bad");
  EXPECT_CODE(stub().Neutralize(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "neutral.face: ");
  req.clear_neutral();
  req.clear_meshes();
  EXPECT_CODE(stub().Neutralize(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "meshes: at least one mesh is required");
}

TEST_F(ServiceTest, InterpolateFacesAndCodes) {
  auto codes = model().Encode({{Received(Faces()[6])}});
  ASSERT_TRUE(codes.ok());
  v1::InterpolateRequest req;
  SetModel(req.mutable_model());
  *req.mutable_start()->mutable_mesh() = WireMesh(Faces()[1]);
  v1::Codes* end = req.mutable_end()->mutable_codes();
  end->mutable_content()->Add((*codes)[0].content.begin(),
                              (*codes)[0].content.end());
  end->mutable_style()->Add((*codes)[0].style.begin(), (*codes)[0].style.end());
  req.set_space(v1::INTERPOLATION_SPACE_BOTH);
  for (float t : {0.0f, 0.5f, 1.0f, 1.5f}) req.add_t(t);
  v1::InterpolateResponse r;
  ASSERT_TRUE(stub().Interpolate(Ctx().get(), req, &r).ok());
  auto want = model().Interpolate({Received(Faces()[1]),
                                   Received(Faces()[6]),
                                   {0.0f, 0.5f, 1.0f, 1.5f},
                                   InterpolationSpace::kBoth});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(r.meshes_size(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(MaxDiff(Positions_(r.meshes(i)), (*want)[i]), kWireMm) << i;
  }

  req.set_space(v1::INTERPOLATION_SPACE_UNSPECIFIED);
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "space must be");
  req.set_space(static_cast<v1::InterpolationSpace>(7));
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "got 7");
  req.set_space(v1::INTERPOLATION_SPACE_STYLE);
  req.set_t(2, std::numeric_limits<float>::infinity());
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "t[2] is not finite");
  req.clear_t();
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "t: at least one value is required");
  req.add_t(0.5f);
  req.clear_end();
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "end is required");
  req.mutable_end()->mutable_codes()->add_content(1.0f);
  EXPECT_CODE(stub().Interpolate(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "end.codes.content: expected 4 floats");
}

TEST_F(ServiceTest, GenerateRig) {
  v1::GenerateRigRequest req;
  SetModel(req.mutable_model());
  *req.mutable_face() = WireMesh(Faces()[2]);
  v1::GenerateRigResponse r;
  ASSERT_TRUE(stub().GenerateRig(Ctx().get(), req, &r).ok());
  auto want = model().GenerateRig({Received(Faces()[2])});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(r.shapes_size(), 3);
  const char* names[] = {"neutral", "smile", "jaw_open"};
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(r.shapes(i).expression(), names[i]);
    EXPECT_LE(MaxDiff(Positions_(r.shapes(i).mesh()), (*want)[i]), kWireMm);
  }

  req.add_expressions("jaw_open");
  req.set_alpha(0.5f);
  r.Clear();
  ASSERT_TRUE(stub().GenerateRig(Ctx().get(), req, &r).ok());
  ASSERT_EQ(r.shapes_size(), 1);
  EXPECT_EQ(r.shapes(0).expression(), "jaw_open");
  want = model().GenerateRig({Received(Faces()[2]), {"jaw_open"}, 0.5f});
  ASSERT_TRUE(want.ok());
  EXPECT_LE(MaxDiff(Positions_(r.shapes(0).mesh()), (*want)[0]), kWireMm);

  req.add_expressions("frown");
  EXPECT_CODE(stub().GenerateRig(Ctx().get(), req, &r), NOT_FOUND,
              "unknown expression \"frown\"");
  req.set_alpha(std::numeric_limits<float>::infinity());
  EXPECT_CODE(stub().GenerateRig(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "alpha must be finite");
  req.clear_face();
  req.set_alpha(1.0f);
  EXPECT_CODE(stub().GenerateRig(Ctx().get(), req, &r), INVALID_ARGUMENT,
              "face is required");
}

TEST_F(ServiceTest, GenerateRigAsGlb) {
  v1::GenerateRigRequest req;
  SetModel(req.mutable_model());
  *req.mutable_face() = WireMesh(Faces()[2]);
  req.add_expressions("jaw_open");  // the base is added
  req.mutable_glb()->set_float_positions(true);
  v1::GenerateRigResponse r;
  ASSERT_TRUE(stub().GenerateRig(Ctx().get(), req, &r).ok());
  EXPECT_EQ(r.shapes_size(), 0);
  auto rig = DecodeRigGlb(r.glb());
  ASSERT_TRUE(rig.ok()) << rig.status();
  auto want =
      model().GenerateRig({Received(Faces()[2]), {"jaw_open", "neutral"}});
  ASSERT_TRUE(want.ok());
  ASSERT_EQ(rig->shapes.size(), 1u);
  EXPECT_EQ(rig->shapes[0].name, "jaw_open");
  // Float positions in metres, read back in mm: only float rounding.
  EXPECT_LE(MaxDiff(rig->base.positions, (*want)[1]), 1e-4);
  EXPECT_LE(MaxDiff(rig->shapes[0].positions, (*want)[0]), 1e-3);
  EXPECT_EQ(rig->base.triangles, model().template_mesh().triangles);
  EXPECT_TRUE(rig->extensions_required.empty());
  // Quantized by default.
  req.mutable_glb()->set_float_positions(false);
  ASSERT_TRUE(stub().GenerateRig(Ctx().get(), req, &r).ok());
  rig = DecodeRigGlb(r.glb());
  ASSERT_TRUE(rig.ok()) << rig.status();
  EXPECT_EQ(rig->extensions_required,
            std::vector<std::string>{"KHR_mesh_quantization"});
  // ARKit names need ICT's 53 shapes.
  req.mutable_glb()->set_names(v1::GlbOptions::NAMES_ARKIT);
  EXPECT_CODE(stub().GenerateRig(Ctx().get(), req, &r), FAILED_PRECONDITION,
              "ARKit names need a model of ICT-FaceKit's 53 shapes");
}

TEST_F(ServiceTest, ExpiredAndCancelledCalls) {
  v1::ListModelsResponse r;
  grpc::ClientContext expired;
  expired.set_deadline(std::chrono::system_clock::now() -
                       std::chrono::seconds(1));
  EXPECT_EQ(stub().ListModels(&expired, {}, &r).error_code(),
            grpc::StatusCode::DEADLINE_EXCEEDED);
  grpc::ClientContext cancelled;
  cancelled.TryCancel();
  EXPECT_EQ(stub().ListModels(&cancelled, {}, &r).error_code(),
            grpc::StatusCode::CANCELLED);
  // The server is fine afterwards and holds no slot.
  EXPECT_TRUE(stub().ListModels(Ctx().get(), {}, &r).ok());
  EXPECT_EQ(h_->server->service().inflight(), 0);
}

TEST(ServiceLimitsTest, InflightLimitGivesResourceExhausted) {
  FaceTuneServiceOptions o;
  o.max_inflight = 0;
  Harness h(o);
  v1::ListModelsResponse r;
  grpc::ClientContext ctx;
  EXPECT_CODE(h.stub->ListModels(&ctx, {}, &r), RESOURCE_EXHAUSTED,
              "in-flight limit (0 calls); retry with backoff");
  EXPECT_EQ(h.server->service().inflight(), 0);
}

TEST(ServiceLimitsTest, ConcurrentCallsAtLimitOneEitherRunOrAreRejected) {
  FaceTuneServiceOptions o;
  o.max_inflight = 1;
  Harness h(o);
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  for (int i = 0; i < 4; ++i) *req.add_contents() = WireMesh(Faces()[i]);
  req.mutable_style()->set_expression("smile");
  constexpr int kCalls = 6;
  std::vector<std::future<grpc::Status>> calls;
  for (int i = 0; i < kCalls; ++i) {
    calls.push_back(std::async(std::launch::async, [&] {
      grpc::ClientContext ctx;
      v1::TransferResponse r;
      return h.stub->Transfer(&ctx, req, &r);
    }));
  }
  int ok = 0, exhausted = 0;
  for (auto& c : calls) {
    const grpc::Status s = c.get();
    if (s.ok()) ++ok;
    if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++exhausted;
  }
  EXPECT_GE(ok, 1);
  EXPECT_EQ(ok + exhausted, kCalls);
  EXPECT_EQ(h.server->service().inflight(), 0);
}

TEST(ServiceLimitsTest, OversizedMessageGivesResourceExhausted) {
  Harness h({}, /*with_models=*/true, /*max_message_bytes=*/4096);
  v1::EncodeRequest req;
  req.mutable_model()->set_name("ict");
  *req.add_meshes() = WireMesh(Faces()[1]);  // ~25 KB
  v1::EncodeResponse r;
  grpc::ClientContext ctx;
  EXPECT_EQ(h.stub->Encode(&ctx, req, &r).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
}

TEST(ServiceLimitsTest, DrainingGivesUnavailable) {
  Harness h;
  h.server->service().StartDraining();
  v1::ListModelsResponse r;
  grpc::ClientContext ctx;
  EXPECT_CODE(h.stub->ListModels(&ctx, {}, &r), UNAVAILABLE,
              "the server is draining");
}

TEST(ServerDrainTest, InFlightCallsFinishDuringShutdown) {
  Harness h;
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  for (int k = 0; k < 3; ++k) {
    for (const Positions& f : Faces()) *req.add_contents() = WireMesh(f);
  }
  req.mutable_style()->set_expression("smile");
  auto call = std::async(std::launch::async, [&] {
    grpc::ClientContext ctx;
    v1::TransferResponse r;
    grpc::Status s = h.stub->Transfer(&ctx, req, &r);
    return std::make_pair(s, r.meshes_size());
  });
  ASSERT_TRUE(WaitUntil([&] { return h.server->service().inflight() > 0; }));
  h.server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::seconds(30));
  const auto [status, meshes] = call.get();
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(meshes, 24);
}

TEST(ServerStartTest, ABusyPortIsAnError) {
  Harness h;
  ServerOptions so;
  so.address = absl::StrCat("127.0.0.1:", h.server->port());
  auto second = Server::Start(h.repo.get(), so);
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(
      std::string(second.status().message()),
      HasSubstr(absl::StrCat("cannot listen on 127.0.0.1:", h.server->port())));
}

// Model calls run on the service's workers, not on gRPC's threads: health
// answers promptly while every worker computes and calls queue (before the
// pool, health took ~2.6 s here with 12 busy clients).
TEST(ServerHealthTest, HealthAnswersPromptlyUnderLoad) {
  Harness h;
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  for (const Positions& f : Faces()) *req.add_contents() = WireMesh(f);
  req.mutable_style()->set_expression("smile");
  std::atomic<bool> stop{false};
  std::atomic<int> ok{0};
  std::vector<std::thread> load;
  for (int i = 0; i < 8; ++i) {
    load.emplace_back([&] {
      while (!stop.load()) {
        grpc::ClientContext ctx;
        v1::TransferResponse r;
        if (h.stub->Transfer(&ctx, req, &r).ok()) ++ok;
      }
    });
  }
  ASSERT_TRUE(WaitUntil([&] { return h.server->service().inflight() >= 4; }));
  double worst_ms = 0;
  for (int i = 0; i < 10; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(HealthStatus(h.health_channel, kFaceTuneServiceName), 1);
    worst_ms = std::max(worst_ms, std::chrono::duration<double, std::milli>(
                                      std::chrono::steady_clock::now() - t0)
                                      .count());
  }
  stop = true;
  for (auto& t : load) t.join();
  EXPECT_LT(worst_ms, 1000.0);
  EXPECT_GT(ok.load(), 0);
  EXPECT_EQ(h.server->service().inflight(), 0);
}

TEST(ServerHealthTest, ReadinessFollowsModelsAndDrain) {
  Harness h({}, /*with_models=*/false);
  EXPECT_EQ(HealthStatus(h.channel, ""), 1);
  EXPECT_EQ(HealthStatus(h.channel, kFaceTuneServiceName), 2);
  EXPECT_EQ(HealthStatus(h.health_channel, ""), 1);
  EXPECT_EQ(HealthStatus(h.health_channel, kFaceTuneServiceName), 2);
  EXPECT_FALSE(h.server->ready());
  v1::ListModelsResponse r;
  grpc::ClientContext ctx;
  ASSERT_TRUE(h.stub->ListModels(&ctx, {}, &r).ok());
  EXPECT_EQ(r.models_size(), 0);
  // Not ready: model calls are UNAVAILABLE, not NOT_FOUND.
  v1::GetModelRequest get;
  get.mutable_model()->set_name("ict");
  v1::GetModelResponse got;
  grpc::ClientContext ctx2;
  EXPECT_CODE(h.stub->GetModel(&ctx2, get, &got), UNAVAILABLE,
              "no model is loaded yet");

  h.dir.AddModel("ict", 1);
  ASSERT_TRUE(h.repo->Reload().ok());
  EXPECT_EQ(HealthStatus(h.channel, kFaceTuneServiceName), 1);
  EXPECT_EQ(HealthStatus(h.health_channel, kFaceTuneServiceName), 1);
  EXPECT_TRUE(h.server->ready());

  h.server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::seconds(1));
  EXPECT_FALSE(h.server->ready());
  EXPECT_LT(HealthStatus(h.health_channel, ""), 0);  // no longer listening
}

TEST(ServerReflectionTest, ListsTheFaceTuneService) {
  Harness h;
  // ServerReflectionRequest{list_services: ""} on the bidi stream, as one
  // request and one response.
  grpc::GenericStub stub(h.channel);
  const std::string req("\x3a\x00", 2);
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::ClientContext ctx;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx,
                 "/grpc.reflection.v1alpha.ServerReflection/"
                 "ServerReflectionInfo",
                 grpc::StubOptions(), &in, &out,
                 [&](grpc::Status s) { done.set_value(s); });
  const grpc::Status s = done.get_future().get();
  ASSERT_TRUE(s.ok()) << s.error_message();
  std::vector<grpc::Slice> slices;
  ASSERT_TRUE(out.Dump(&slices).ok());
  std::string bytes;
  for (const auto& sl : slices) {
    bytes.append(reinterpret_cast<const char*>(sl.begin()), sl.size());
  }
  EXPECT_NE(bytes.find("facetune.v1.FaceTune"), std::string::npos);
  EXPECT_NE(bytes.find("grpc.health.v1.Health"), std::string::npos);
}

TEST(ServerHotReloadTest, NewestVersionServesAndHeldModelsKeepWorking) {
  Harness h;
  const std::shared_ptr<const FaceModel> held = h.Model(3);
  h.dir.AddModel("ict", 5);
  std::filesystem::remove_all(std::filesystem::path(h.dir.root()) / "ict" /
                              "3");
  ASSERT_TRUE(h.repo->Reload().ok());
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  *req.add_contents() = WireMesh(Faces()[1]);
  req.mutable_style()->set_expression("smile");
  v1::TransferResponse r;
  grpc::ClientContext ctx;
  ASSERT_TRUE(h.stub->Transfer(&ctx, req, &r).ok());
  EXPECT_EQ(r.model().version(), 5);
  // The handle taken before the reload (version 3, now unloaded) still runs.
  auto out = held->Transfer({{Faces()[1]}, StyleFromClass{"smile"}});
  EXPECT_TRUE(out.ok()) << out.status();
  req.mutable_model()->set_version(3);
  grpc::ClientContext ctx2;
  EXPECT_CODE(h.stub->Transfer(&ctx2, req, &r), NOT_FOUND,
              "model 'ict' has no version 3; loaded versions: 1, 5");
}

}  // namespace
}  // namespace facetune::server
