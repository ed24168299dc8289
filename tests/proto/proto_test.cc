// The facetune.v1 API as generated C++: every request message survives a
// serialize/parse round trip with its fields set, and the service descriptor
// lists exactly the RPCs the server and CLI implement (a renamed, added or
// removed RPC fails here before it breaks a client).
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "facetune/v1/facetune.grpc.pb.h"
#include "facetune/v1/facetune.pb.h"
#include "google/protobuf/descriptor.h"
#include "google/protobuf/util/message_differencer.h"

namespace facetune {
namespace {

using google::protobuf::Message;
using google::protobuf::util::MessageDifferencer;

// Serializes `in`, parses the bytes into a fresh message of the same type and
// checks that nothing was lost. Returns the wire size.
template <typename T>
size_t RoundTrip(const T& in) {
  std::string bytes;
  EXPECT_TRUE(in.SerializeToString(&bytes)) << in.GetTypeName();
  T out;
  EXPECT_TRUE(out.ParseFromString(bytes)) << in.GetTypeName();
  EXPECT_TRUE(MessageDifferencer::Equals(in, out))
      << in.GetTypeName() << "\nin:  " << in.ShortDebugString()
      << "\nout: " << out.ShortDebugString();
  return bytes.size();
}

v1::ModelRef Ref(const std::string& name, int64_t version) {
  v1::ModelRef ref;
  ref.set_name(name);
  ref.set_version(version);
  return ref;
}

// Bytes with an embedded NUL and high bytes: `bytes` must not be treated as
// a C string.
std::string FakeDraco() { return std::string("DRACO\x02\x02\x00\xff", 9); }

void SetCodes(v1::Codes* codes) {
  codes->add_content(1.5f);
  codes->add_content(-2.0f);
  codes->add_style(0.25f);
}

TEST(ProtoTest, EncodeRequestRoundTrips) {
  v1::EncodeRequest req;
  *req.mutable_model() = Ref("ict-coupled", 3);
  req.add_meshes()->set_draco(FakeDraco());
  req.add_meshes()->set_draco("second");
  EXPECT_GT(RoundTrip(req), 0u);
  EXPECT_EQ(req.meshes(0).draco().size(), 9u);
}

TEST(ProtoTest, DecodeRequestRoundTrips) {
  v1::DecodeRequest req;
  *req.mutable_model() = Ref("ict-coupled", 0);
  SetCodes(req.add_codes());
  req.mutable_output()->set_position_bits(0);  // set to 0: lossless
  req.mutable_output()->set_full_mesh(true);
  RoundTrip(req);
  // Presence (one-field oneof): an explicit 0 is not unset (= 15).
  v1::DecodeRequest parsed;
  ASSERT_TRUE(parsed.ParseFromString(req.SerializeAsString()));
  EXPECT_TRUE(parsed.output().has_position_bits());
  EXPECT_FALSE(v1::OutputOptions().has_position_bits());
}

TEST(ProtoTest, TransferRequestRoundTripsEveryStyleSource) {
  v1::TransferRequest req;
  *req.mutable_model() = Ref("ict-coupled", 2);
  req.add_contents()->set_draco(FakeDraco());
  req.set_alpha(0.5f);
  req.mutable_neutral()->mutable_face()->set_draco("resting face");
  req.set_return_codes(true);

  req.mutable_style()->mutable_mesh()->set_draco(FakeDraco());
  EXPECT_EQ(req.style().source_case(), v1::Style::kMesh);
  RoundTrip(req);

  req.mutable_style()->mutable_code()->add_values(0.1f);
  EXPECT_EQ(req.style().source_case(), v1::Style::kCode);
  RoundTrip(req);

  req.mutable_style()->set_expression("mouth_stretch");
  EXPECT_EQ(req.style().source_case(), v1::Style::kExpression);
  RoundTrip(req);

  // alpha has presence: unset means 1.0 to the server.
  EXPECT_FALSE(v1::TransferRequest().has_alpha());
  EXPECT_TRUE(req.has_alpha());
}

TEST(ProtoTest, NeutralizeRequestRoundTrips) {
  v1::NeutralizeRequest req;
  *req.mutable_model() = Ref("ict-coupled", 0);
  req.add_meshes()->set_draco(FakeDraco());
  // No neutral source set: the model's neutral class code.
  EXPECT_EQ(req.neutral().source_case(), v1::NeutralStyle::SOURCE_NOT_SET);
  RoundTrip(req);
  req.mutable_neutral()->mutable_code()->add_values(-0.5f);
  RoundTrip(req);
}

TEST(ProtoTest, InterpolateRequestRoundTrips) {
  v1::InterpolateRequest req;
  *req.mutable_model() = Ref("ict-coupled", 1);
  req.mutable_start()->mutable_mesh()->set_draco(FakeDraco());
  SetCodes(req.mutable_end()->mutable_codes());
  req.set_space(v1::INTERPOLATION_SPACE_BOTH);
  for (float t : {-0.5f, 0.0f, 0.5f, 1.0f, 1.5f}) req.add_t(t);  // extrapolate
  RoundTrip(req);
  EXPECT_EQ(req.t_size(), 5);
}

TEST(ProtoTest, GenerateRigRequestRoundTrips) {
  v1::GenerateRigRequest req;
  *req.mutable_model() = Ref("ict-coupled", 0);
  req.mutable_face()->set_draco(FakeDraco());
  req.add_expressions("smile");
  req.add_expressions("jaw_left");
  req.set_alpha(1.25f);
  RoundTrip(req);
}

TEST(ProtoTest, ModelRequestsAndInfoRoundTrip) {
  RoundTrip(v1::ListModelsRequest());
  v1::GetModelRequest get;
  *get.mutable_model() = Ref("ict-coupled", 0);
  get.set_omit_template(true);
  RoundTrip(get);

  v1::GetModelResponse resp;
  *resp.mutable_info()->mutable_model() = Ref("ict-coupled", 7);
  resp.mutable_info()->add_expressions("neutral");
  resp.mutable_info()->set_content_size(64);
  resp.mutable_info()->set_style_size(16);
  resp.mutable_info()->set_vertex_count(6706);
  resp.mutable_info()->set_face_count(13120);
  resp.mutable_info()->set_units("mm");
  (*resp.mutable_info()->mutable_metadata())["preset"] = "quick";
  resp.mutable_template_mesh()->set_draco(FakeDraco());
  RoundTrip(resp);
}

// The service as clients see it: exactly these methods, unary, with these
// request and response types.
TEST(ProtoTest, ServiceListsExactlyTheExpectedMethods) {
  // The generated pool, which server reflection also serves.
  const google::protobuf::ServiceDescriptor* service =
      google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
          "facetune.v1.FaceTune");
  ASSERT_NE(service, nullptr);
  EXPECT_EQ(service->full_name(), "facetune.v1.FaceTune");
  EXPECT_EQ(std::string(v1::FaceTune::service_full_name()),
            "facetune.v1.FaceTune");

  const std::set<std::string> expected = {
      "Encode",      "Decode",     "Transfer", "Neutralize", "Interpolate",
      "GenerateRig", "ListModels", "GetModel", "Retarget",   "Register"};
  std::set<std::string> actual;
  for (int i = 0; i < service->method_count(); ++i) {
    const google::protobuf::MethodDescriptor* m = service->method(i);
    actual.insert(m->name());
    // Retarget alone streams, both ways.
    const bool stream = m->name() == "Retarget";
    EXPECT_EQ(m->client_streaming(), stream) << m->name();
    EXPECT_EQ(m->server_streaming(), stream) << m->name();
    EXPECT_EQ(m->input_type()->name(), m->name() + "Request");
    EXPECT_EQ(m->output_type()->name(), m->name() + "Response");
  }
  EXPECT_EQ(service->method_count(), static_cast<int>(expected.size()));
  EXPECT_EQ(actual, expected);
}

// The wire contract's field numbers for the types every RPC shares: changing
// one silently breaks deployed clients.
TEST(ProtoTest, SharedFieldNumbersAreStable) {
  const auto* mesh = v1::Mesh::descriptor();
  ASSERT_NE(mesh->FindFieldByName("draco"), nullptr);
  EXPECT_EQ(mesh->FindFieldByName("draco")->number(), 1);
  EXPECT_EQ(mesh->field_count(), 1);
  const auto* ref = v1::ModelRef::descriptor();
  EXPECT_EQ(ref->FindFieldByName("name")->number(), 1);
  EXPECT_EQ(ref->FindFieldByName("version")->number(), 2);
  EXPECT_EQ(ref->FindFieldByName("version")->type(),
            google::protobuf::FieldDescriptor::TYPE_INT64);
}

// Debian 12's python3-grpc-tools (1.14, protoc 3.6) rejects proto3
// `optional`; presence uses one-field oneofs instead (wire-identical). Keep it
// that way, or the Python client cannot be generated on Debian.
TEST(ProtoTest, NoProto3OptionalFields) {
  const google::protobuf::FileDescriptor* file = v1::Mesh::descriptor()->file();
  for (int m = 0; m < file->message_type_count(); ++m) {
    const google::protobuf::Descriptor* message = file->message_type(m);
    for (int f = 0; f < message->field_count(); ++f) {
      EXPECT_FALSE(message->field(f)->has_optional_keyword())
          << message->field(f)->full_name();
    }
  }
  EXPECT_TRUE(v1::OutputOptions::descriptor()
                  ->FindFieldByName("position_bits")
                  ->containing_oneof() != nullptr);
}

}  // namespace
}  // namespace facetune
