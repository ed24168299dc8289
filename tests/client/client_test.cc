// The facetune CLI's client functions (client/commands.h, client/batch.h,
// client/channel.h) against the real facetune-server library on loopback
// (port 0) with a real bundle (tests/core/model's IctTestModel), plus proxy
// services in front of it that fail on purpose (UNAVAILABLE, ...) or count
// calls and record metadata.
#include <arpa/inet.h>
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "client/batch.h"
#include "client/channel.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "nlohmann/json.hpp"
#include "server/model_repository.h"
#include "server/server.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using ::facetune::server::ModelRepository;
using ::facetune::server::ModelRepositoryOptions;
using ::facetune::server::Server;
using ::facetune::server::ServerOptions;
using ::facetune::server::testing::TempRepository;
using ::facetune::testing::IctTestModel;
using ::testing::HasSubstr;
using ::testing::Not;

// 15-bit output quantization over a ~200 mm face: ~0.005 mm.
constexpr double kWireMm = 0.02;
// Raw float32 both ways: only libtorch's thread-count-dependent rounding.
constexpr double kRawMm = 1e-3;

const std::vector<Positions>& Faces() { return IctTestModel().faces; }

double MaxDiff(const Positions& a, const Positions& b) {
  if (a.rows() != b.rows()) return std::numeric_limits<double>::infinity();
  return (a - b).cwiseAbs().maxCoeff();
}

Mesh ReadBack(const std::string& path) {
  ReadMeshOptions o;
  o.validate.reject_degenerate_faces = false;
  auto m = ReadMesh(path, o);
  EXPECT_TRUE(m.ok()) << path << ": " << m.status();
  return m.ok() ? *m : Mesh();
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  socklen_t len = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

// A real repository (ict versions 1 and 3) and server.
struct Backend {
  explicit Backend(const std::string& address = "127.0.0.1:0",
                   const server::TlsOptions& tls = {},
                   const std::string& token = "") {
    dir.AddModel("ict", 1);
    dir.AddModel("ict", 3);
    ModelRepositoryOptions ro;
    ro.root = dir.root();
    auto r = ModelRepository::Create(ro);
    EXPECT_TRUE(r.ok()) << r.status();
    repo = *std::move(r);
    ServerOptions so;
    so.address = address;
    so.service.workers = 2;
    so.service.bearer_token = token;
    so.tls = tls;
    auto s = Server::Start(repo.get(), so);
    EXPECT_TRUE(s.ok()) << s.status();
    server = *std::move(s);
    target = absl::StrCat("127.0.0.1:", server->port());
  }
  std::shared_ptr<const FaceModel> Model(int64_t version = 3) const {
    auto m = repo->Get("ict", version);
    EXPECT_TRUE(m.ok()) << m.status();
    return (*m)->model;
  }
  TempRepository dir;
  std::unique_ptr<ModelRepository> repo;
  std::unique_ptr<Server> server;
  std::string target;
};

std::shared_ptr<grpc::Channel> Connect(const std::string& target) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 200);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(),
                                   args);
}

// A FaceTune service that forwards to a backend, after failing the first
// `failures` calls (any method) with `code`, and records each call's
// authorization metadata.
class ProxyService final : public v1::FaceTune::Service {
 public:
  ProxyService(const std::string& backend, int failures, grpc::StatusCode code)
      : backend_(v1::FaceTune::NewStub(Connect(backend))),
        failures_(failures),
        code_(code) {}

  int calls() const { return calls_.load(); }
  // Each call waits this long before it is answered.
  void set_delay_ms(int ms) { delay_ms_ = ms; }
  std::vector<std::string> authorizations() const {
    absl::MutexLock lock(&mu_);
    return authorizations_;
  }

#define FACETUNE_PROXY(Method)                                   \
  grpc::Status Method(grpc::ServerContext* context,              \
                      const v1::Method##Request* request,        \
                      v1::Method##Response* response) override { \
    if (grpc::Status s = Before(context); !s.ok()) return s;     \
    grpc::ClientContext forward;                                 \
    return backend_->Method(&forward, *request, response);       \
  }
  FACETUNE_PROXY(Encode)
  FACETUNE_PROXY(Decode)
  FACETUNE_PROXY(Transfer)
  FACETUNE_PROXY(Neutralize)
  FACETUNE_PROXY(Interpolate)
  FACETUNE_PROXY(GenerateRig)
  FACETUNE_PROXY(ListModels)
  FACETUNE_PROXY(GetModel)
#undef FACETUNE_PROXY

 private:
  grpc::Status Before(grpc::ServerContext* context) {
    calls_.fetch_add(1);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_.load()));
    {
      absl::MutexLock lock(&mu_);
      const auto& md = context->client_metadata();
      auto it = md.find("authorization");
      authorizations_.push_back(
          it == md.end() ? std::string("<none>")
                         : std::string(it->second.data(), it->second.size()));
    }
    if (failures_.fetch_sub(1) > 0) {
      return grpc::Status(code_, "proxy: failing on purpose");
    }
    return grpc::Status::OK;
  }

  std::unique_ptr<v1::FaceTune::Stub> backend_;
  std::atomic<int> failures_;
  const grpc::StatusCode code_;
  std::atomic<int> calls_{0};
  std::atomic<int> delay_ms_{0};
  mutable absl::Mutex mu_;
  std::vector<std::string> authorizations_ ABSL_GUARDED_BY(mu_);
};

struct Proxy {
  Proxy(const std::string& backend, int failures,
        grpc::StatusCode code = grpc::StatusCode::UNAVAILABLE)
      : service(backend, failures, code) {
    grpc::ServerBuilder b;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(&service);
    server = b.BuildAndStart();
    EXPECT_NE(server, nullptr);
    target = absl::StrCat("127.0.0.1:", port);
  }
  ~Proxy() { server->Shutdown(); }
  ProxyService service;
  int port = 0;
  std::unique_ptr<grpc::Server> server;
  std::string target;
};

class ClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    backend_ = new Backend();
    channel_ = new std::shared_ptr<grpc::Channel>(Connect(backend_->target));
    stub_ = v1::FaceTune::NewStub(*channel_).release();
  }
  static void TearDownTestSuite() {
    delete stub_;
    delete channel_;
    delete backend_;
  }
  void SetUp() override {
    tmp_ = fs::path(::testing::TempDir()) /
           absl::StrCat(
               "facetune-client-test-", getpid(), "-",
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(tmp_);
    fs::create_directories(tmp_);
  }
  void TearDown() override { fs::remove_all(tmp_); }

  static const FaceModel& model() { return *backend_->Model(); }
  static const Mesh& tmpl() { return model().template_mesh(); }

  // Face i of the test model with the template's triangles, written to
  // tmp_/name.
  std::string WriteFace(int i, const std::string& name) const {
    Mesh m;
    m.positions = Faces()[i];
    m.triangles = tmpl().triangles;
    const std::string path = (tmp_ / name).string();
    EXPECT_TRUE(WriteMesh(path, m).ok());
    return path;
  }
  std::string Path(const std::string& name) const {
    return (tmp_ / name).string();
  }
  static ClientOptions Raw() {
    ClientOptions o;
    o.input_position_bits = 0;
    o.deadline_seconds = 120;
    return o;
  }
  static FaceTuneClient MakeClient(ClientOptions o = Raw()) {
    return FaceTuneClient(stub_, o);
  }

  static Backend* backend_;
  static std::shared_ptr<grpc::Channel>* channel_;
  static v1::FaceTune::Stub* stub_;
  fs::path tmp_;
};
Backend* ClientTest::backend_ = nullptr;
std::shared_ptr<grpc::Channel>* ClientTest::channel_ = nullptr;
v1::FaceTune::Stub* ClientTest::stub_ = nullptr;

// --------------------------------------------------------------------------
// models

TEST_F(ClientTest, ModelsListsEveryVersionNewestFirst) {
  FaceTuneClient client = MakeClient();
  std::ostringstream out;
  ASSERT_TRUE(RunModels(client, {}, out).ok());
  const std::string text = out.str();
  EXPECT_THAT(text, HasSubstr("NAME"));
  const size_t v3 = text.find("ict                 3 ");
  const size_t v1 = text.find("ict                 1 ");
  ASSERT_NE(v3, std::string::npos) << text;
  ASSERT_NE(v1, std::string::npos) << text;
  EXPECT_LT(v3, v1);
  EXPECT_THAT(text, HasSubstr("6706"));
  EXPECT_THAT(text, HasSubstr("neutral,smile,jaw_open"));

  ModelsCommand json_command;
  json_command.json = true;
  std::ostringstream json_out;
  ASSERT_TRUE(RunModels(client, json_command, json_out).ok());
  const auto doc = nlohmann::json::parse(json_out.str());
  ASSERT_EQ(doc["models"].size(), 2u);
  EXPECT_EQ(doc["models"][0]["model"]["name"], "ict");
  EXPECT_EQ(doc["models"][0]["vertex_count"], 6706);
}

TEST_F(ClientTest, ModelsDescribesOneAndWritesItsTemplate) {
  FaceTuneClient client = MakeClient();
  ModelsCommand c;
  c.name = "ict";
  c.version = 1;
  c.template_output = Path("template.ply");
  std::ostringstream out;
  ASSERT_TRUE(RunModels(client, c, out).ok());
  EXPECT_THAT(out.str(), HasSubstr("ict version 1"));
  EXPECT_THAT(out.str(), HasSubstr("6706 vertices"));
  EXPECT_THAT(out.str(), HasSubstr("expressions: neutral, smile, jaw_open"));
  const Mesh t = ReadBack(c.template_output);
  EXPECT_EQ(t.num_vertices(), tmpl().num_vertices());
  EXPECT_EQ(t.num_faces(), tmpl().num_faces());
  EXPECT_LT(MaxDiff(t.positions, tmpl().positions), kWireMm);

  c.name = "nope";
  c.template_output.clear();
  const absl::Status s = RunModels(client, c, out);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("GetModel"));
}

// --------------------------------------------------------------------------
// transfer

TEST_F(ClientTest, TransferExpressionMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.ply");
  c.expression = "smile";
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().Transfer({Faces()[1]}, StyleFromClass{"smile"});
  ASSERT_TRUE(expected.ok());
  const Mesh out = ReadBack(c.output);
  EXPECT_LT(MaxDiff(out.positions, (*expected)[0]), kRawMm);
  EXPECT_TRUE(CheckSameTopology(out, tmpl()).ok());
  // The result is not the input: the expression changed something.
  EXPECT_GT(MaxDiff(out.positions, Faces()[1]), 0.1);
}

TEST_F(ClientTest, TransferWritesEveryFormat) {
  FaceTuneClient client(stub_, ClientOptions{});  // 15 bits both ways
  auto expected = model().Transfer({Faces()[2]}, StyleFromClass{"jaw_open"});
  ASSERT_TRUE(expected.ok());
  v1::ModelRef ict;
  ict.set_name("ict");
  auto wire_template = client.Template(ict);
  ASSERT_TRUE(wire_template.ok()) << wire_template.status();
  const Triangles& wire_triangles = (*wire_template)->mesh.triangles;
  for (const char* ext : {"obj", "ply", "off", "stl", "drc"}) {
    TransferCommand c;
    c.input = WriteFace(2, absl::StrCat("in.", ext));
    if (std::string(ext) == "stl") {
      // STL inputs carry GetModel's triangle order (see ReadWireMesh).
      Mesh m;
      m.positions = Faces()[2];
      m.triangles = wire_triangles;
      ASSERT_TRUE(WriteMesh(c.input, m).ok());
    }
    c.output = Path(absl::StrCat("out.", ext));
    c.expression = "jaw_open";
    ASSERT_TRUE(RunTransfer(client, c).ok()) << ext;
    const Mesh out = ReadBack(c.output);
    EXPECT_EQ(out.num_vertices(), 6706) << ext;
    EXPECT_EQ(out.num_faces(), tmpl().num_faces()) << ext;
    // Input and output both quantized at 15 bits. An STL input gets its
    // vertex order back from the template's triangles; an STL output, read
    // back, is numbered in order of first appearance, so compare the faces'
    // corners.
    if (std::string(ext) != "stl") {
      EXPECT_LT(MaxDiff(out.positions, (*expected)[0]), 0.05) << ext;
    } else {
      double worst = 0;
      for (int64_t k = 0; k < out.num_faces(); ++k) {
        for (int j = 0; j < 3; ++j) {
          worst =
              std::max<double>(worst, (out.positions.row(out.triangles(k, j)) -
                                       (*expected)[0].row(wire_triangles(k, j)))
                                          .cwiseAbs()
                                          .maxCoeff());
        }
      }
      EXPECT_LT(worst, 0.05);
    }
  }

  // An STL whose triangles are not the template's is refused.
  std::ofstream(Path("tri.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  Mesh tri = ReadBack(Path("tri.obj"));
  ASSERT_TRUE(WriteMesh(Path("tri.stl"), tri).ok());
  TransferCommand c;
  c.input = Path("tri.stl");
  c.output = Path("x.obj");
  c.expression = "smile";
  const absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("STL keeps no vertex order"));
}

TEST_F(ClientTest, TransferStyleMeshAlphaNeutralAndCodes) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.style_mesh = WriteFace(4, "style.obj");
  c.alpha = 0.5f;
  c.neutral.face = WriteFace(0, "rest.obj");
  c.output_options.position_bits = 0;
  c.codes_output = Path("codes.json");
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().TransferWithCodes(
      {Faces()[1]}, StyleFromMesh{Faces()[4]}, 0.5f, StyleFromMesh{Faces()[0]});
  ASSERT_TRUE(expected.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, expected->faces[0]), kRawMm);
  auto codes = ReadCodesFile(c.codes_output);
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->model.version(), 3);
  ASSERT_EQ(codes->codes.size(), 1u);
  ASSERT_EQ(codes->codes[0].style_size(), model().style_dim());
  for (int k = 0; k < model().style_dim(); ++k) {
    EXPECT_NEAR(codes->codes[0].style(k), expected->codes.style[0][k], 1e-4);
  }

  // A style code from that file gives the same face at alpha 1.
  TransferCommand from_code;
  from_code.input = c.input;
  from_code.output = Path("from_code.obj");
  from_code.style_code = c.codes_output;
  from_code.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, from_code).ok());
  EXPECT_LT(MaxDiff(ReadBack(from_code.output).positions, expected->faces[0]),
            kRawMm);
}

TEST_F(ClientTest, TransferAChangeFromTheSourcesNeutral) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.style_mesh = WriteFace(4, "style.obj");
  c.style_neutral = WriteFace(6, "style_rest.obj");
  c.support_mm = 0.5f;
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunTransfer(client, c).ok());
  auto expected = model().Transfer(
      {Faces()[1]}, StyleFromChange{Faces()[4], Faces()[6], 0.5f});
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, (*expected)[0]), kRawMm);
  // Not what the style mesh alone gives.
  auto absolute = model().Transfer({Faces()[1]}, StyleFromMesh{Faces()[4]});
  ASSERT_TRUE(absolute.ok());
  EXPECT_GT(MaxDiff((*absolute)[0], (*expected)[0]), 1e-3);
  // --style-neutral needs --style-mesh.
  c.style_mesh.clear();
  c.expression = "smile";
  const absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("--style-neutral"));
}

TEST_F(ClientTest, TransferErrorsNameTheProblem) {
  FaceTuneClient client = MakeClient();
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.expression = "no_such_class";
  absl::Status s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("Transfer: "));
  EXPECT_THAT(s.message(), HasSubstr("no_such_class"));
  EXPECT_FALSE(fs::exists(c.output));

  c.expression = "smile";
  c.style_mesh = c.input;
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("exactly one"));

  c.style_mesh.clear();
  c.model.name = "missing-model";
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;

  c.model.name = "ict";
  c.input = Path("missing.obj");
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_THAT(s.message(), HasSubstr("missing.obj"));

  // A mesh of another topology: the server names the expected template.
  std::ofstream(Path("tri.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  c.input = Path("tri.obj");
  s = RunTransfer(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("6706"));
}

// --------------------------------------------------------------------------
// encode, decode

TEST_F(ClientTest, EncodeThenDecodeMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  EncodeCommand e;
  e.inputs = {WriteFace(1, "a.obj"), WriteFace(3, "b.ply")};
  e.output = Path("codes.json");
  std::ostringstream unused;
  ASSERT_TRUE(RunEncode(client, e, unused).ok());
  auto file = ReadCodesFile(e.output);
  ASSERT_TRUE(file.ok()) << file.status();
  EXPECT_EQ(file->model.name(), "ict");
  EXPECT_EQ(file->model.version(), 3);
  EXPECT_EQ(file->inputs, e.inputs);
  auto expected = model().Encode({Faces()[1], Faces()[3]});
  ASSERT_TRUE(expected.ok());
  ASSERT_EQ(file->codes.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(file->codes[i].content_size(), model().content_dim());
    ASSERT_EQ(file->codes[i].style_size(), model().style_dim());
    for (int k = 0; k < model().content_dim(); ++k) {
      EXPECT_NEAR(file->codes[i].content(k), expected->content[i][k], 1e-4);
    }
  }

  // To stdout.
  e.output = "-";
  std::ostringstream out;
  ASSERT_TRUE(RunEncode(client, e, out).ok());
  EXPECT_THAT(out.str(), HasSubstr("\"content\""));

  DecodeCommand d;
  d.codes = Path("codes.json");
  d.outputs = {Path("a_out.obj"), Path("b_out.drc")};
  ASSERT_TRUE(RunDecode(client, d).ok());
  auto decoded = model().Decode(*expected);
  ASSERT_TRUE(decoded.ok());
  EXPECT_LT(MaxDiff(ReadBack(d.outputs[0]).positions, (*decoded)[0]), kWireMm);
  EXPECT_LT(MaxDiff(ReadBack(d.outputs[1]).positions, (*decoded)[1]), kWireMm);

  d.outputs.pop_back();
  const absl::Status s = RunDecode(client, d);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("holds 2 codes but 1 output"));
}

TEST_F(ClientTest, CodesFileErrorsNameTheFile) {
  std::ofstream(Path("bad.json"))
      << R"({"codes": [{"content": [1], "style": "x"}]})";
  auto r = ReadCodesFile(Path("bad.json"));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("bad.json"));
  EXPECT_THAT(r.status().message(), HasSubstr("codes[0]"));
  std::ofstream(Path("notjson.json")) << "{";
  EXPECT_FALSE(ReadCodesFile(Path("notjson.json")).ok());
}

// --------------------------------------------------------------------------
// neutralize, interpolate, rig

TEST_F(ClientTest, NeutralizeMatchesTheModel) {
  FaceTuneClient client = MakeClient();
  NeutralizeCommand c;
  c.input = WriteFace(5, "face.off");
  c.output = Path("neutral.obj");
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunNeutralize(client, c).ok());
  auto expected = model().Neutralize({Faces()[5]});
  ASSERT_TRUE(expected.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, (*expected)[0]), kRawMm);

  c.neutral.face = WriteFace(0, "rest.obj");
  c.output = Path("neutral2.obj");
  ASSERT_TRUE(RunNeutralize(client, c).ok());
  auto with_face = model().Neutralize({Faces()[5]}, &Faces()[0]);
  ASSERT_TRUE(with_face.ok());
  EXPECT_LT(MaxDiff(ReadBack(c.output).positions, (*with_face)[0]), kRawMm);
}

TEST_F(ClientTest, InterpolateWritesOneFacePerT) {
  FaceTuneClient client = MakeClient();
  InterpolateCommand c;
  c.start = WriteFace(1, "a.obj");
  c.end = WriteFace(2, "b.obj");
  c.space = "style";
  c.t = {0.0f, 0.5f, 1.0f};
  c.output_dir = Path("interp");
  c.format = "ply";
  c.output_options.position_bits = 0;
  std::vector<std::string> written;
  ASSERT_TRUE(RunInterpolate(client, c, &written).ok());
  ASSERT_EQ(written.size(), 3u);
  EXPECT_EQ(fs::path(written[1]).filename(), "001.ply");
  auto expected = model().Interpolate(Faces()[1], Faces()[2], c.t,
                                      InterpolationSpace::kStyle);
  ASSERT_TRUE(expected.ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(MaxDiff(ReadBack(written[i]).positions, (*expected)[i]), kRawMm);
  }

  // A codes file as the start gives the same faces.
  EncodeCommand e;
  e.inputs = {c.start};
  e.output = Path("a.json");
  std::ostringstream unused;
  ASSERT_TRUE(RunEncode(client, e, unused).ok());
  c.start = e.output;
  c.output_dir = Path("interp2");
  written.clear();
  ASSERT_TRUE(RunInterpolate(client, c, &written).ok());
  EXPECT_LT(MaxDiff(ReadBack(written[2]).positions, (*expected)[2]), 1e-2);

  c.space = "sideways";
  EXPECT_EQ(RunInterpolate(client, c).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(ClientTest, RigWritesEveryClassAndAManifest) {
  FaceTuneClient client = MakeClient();
  RigCommand c;
  c.input = WriteFace(1, "avatar.obj");
  c.output_dir = Path("rig");
  c.output_options.position_bits = 0;
  ASSERT_TRUE(RunRig(client, c).ok());
  auto expected = model().GenerateRig(Faces()[1], {});
  ASSERT_TRUE(expected.ok());
  const std::vector<std::string> names = {"neutral", "smile", "jaw_open"};
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string file = Path("rig/" + names[i] + ".obj");
    EXPECT_LT(MaxDiff(ReadBack(file).positions, (*expected)[i]), kRawMm)
        << names[i];
  }
  std::ifstream in(Path("rig/rig.json"));
  const auto manifest = nlohmann::json::parse(in);
  EXPECT_EQ(manifest["model"]["version"], 3);
  EXPECT_EQ(manifest["base"], "neutral.obj");
  ASSERT_EQ(manifest["shapes"].size(), 3u);
  EXPECT_EQ(manifest["shapes"][1]["expression"], "smile");
  EXPECT_EQ(manifest["shapes"][1]["file"], "smile.obj");

  // Selected classes at half intensity, as .drc.
  c.expressions = {"jaw_open"};
  c.alpha = 0.5f;
  c.format = "drc";
  c.output_dir = Path("rig2");
  ASSERT_TRUE(RunRig(client, c).ok());
  auto half = model().GenerateRig(Faces()[1], {"jaw_open"}, 0.5f);
  ASSERT_TRUE(half.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("rig2/jaw_open.drc")).positions, (*half)[0]),
            kWireMm);
  EXPECT_FALSE(fs::exists(Path("rig2/smile.drc")));

  c.expressions = {"frown"};
  c.output_dir = Path("rig3");
  const absl::Status s = RunRig(client, c);
  EXPECT_EQ(s.code(), absl::StatusCode::kNotFound) << s;
  EXPECT_FALSE(fs::exists(Path("rig3/rig.json")));
}

// --------------------------------------------------------------------------
// Deadlines, retries, token

TEST_F(ClientTest, RetriesUnavailableThenSucceeds) {
  Proxy proxy(backend_->target, /*failures=*/2);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions o = Raw();
  o.retry.retries = 3;
  o.retry.initial_backoff_seconds = 0.01;
  FaceTuneClient client(stub.get(), o);
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.expression = "smile";
  ASSERT_TRUE(RunTransfer(client, c).ok());
  EXPECT_EQ(client.retries(), 2);
  // Transfer failed twice, then passed; then GetModel for the template.
  EXPECT_EQ(proxy.service.calls(), 4);
  EXPECT_TRUE(fs::exists(c.output));
}

TEST_F(ClientTest, RetriesResourceExhaustedButNotOtherCodes) {
  {
    Proxy proxy(backend_->target, 1, grpc::StatusCode::RESOURCE_EXHAUSTED);
    auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
    ClientOptions o = Raw();
    o.retry.retries = 1;
    o.retry.initial_backoff_seconds = 0.01;
    FaceTuneClient client(stub.get(), o);
    EXPECT_TRUE(client.ListModels().ok());
    EXPECT_EQ(proxy.service.calls(), 2);
  }
  {
    Proxy proxy(backend_->target, 1, grpc::StatusCode::INVALID_ARGUMENT);
    auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
    ClientOptions o = Raw();
    o.retry.retries = 3;
    o.retry.initial_backoff_seconds = 0.01;
    FaceTuneClient client(stub.get(), o);
    const auto r = client.ListModels();
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(proxy.service.calls(), 1);
  }
}

TEST_F(ClientTest, GivesUpAfterTheRetriesWithTheLastStatus) {
  Proxy proxy(backend_->target, /*failures=*/10);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions o = Raw();
  o.retry.retries = 2;
  o.retry.initial_backoff_seconds = 0.05;
  FaceTuneClient client(stub.get(), o);
  const auto start = std::chrono::steady_clock::now();
  const auto r = client.ListModels();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(r.status().message(), HasSubstr("after 3 attempts"));
  EXPECT_THAT(r.status().message(), HasSubstr("failing on purpose"));
  EXPECT_EQ(proxy.service.calls(), 3);
  // Backoffs of at least 0.025 + 0.05 s (jitter 0.5).
  EXPECT_GE(seconds, 0.07);
}

TEST_F(ClientTest, RetriesUntilALateServerStarts) {
  const int port = FreePort();
  auto stub = v1::FaceTune::NewStub(Connect(absl::StrCat("127.0.0.1:", port)));
  ClientOptions o = Raw();
  o.retry.retries = 12;
  o.retry.initial_backoff_seconds = 0.1;
  o.retry.max_backoff_seconds = 0.5;
  FaceTuneClient client(stub.get(), o);
  std::unique_ptr<Backend> late;
  std::thread starter([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    late = std::make_unique<Backend>(absl::StrCat("127.0.0.1:", port));
  });
  const auto r = client.ListModels();
  starter.join();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->models_size(), 2);
  EXPECT_GE(client.retries(), 1);
}

TEST_F(ClientTest, DeadlineExceededIsNotRetried) {
  Proxy proxy(backend_->target, 0);
  proxy.service.set_delay_ms(500);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions o = Raw();
  o.deadline_seconds = 0.1;
  o.retry.retries = 3;
  FaceTuneClient client(stub.get(), o);
  const auto r = client.ListModels();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_EQ(client.attempts(), 1);
  EXPECT_EQ(proxy.service.calls(), 1);
}

TEST_F(ClientTest, SendsTheBearerTokenOnEveryCall) {
  Proxy proxy(backend_->target, 0);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions o = Raw();
  o.token = "s3cret";
  FaceTuneClient client(stub.get(), o);
  RigCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output_dir = Path("rig");
  ASSERT_TRUE(RunRig(client, c).ok());
  const auto seen = proxy.service.authorizations();
  ASSERT_GE(seen.size(), 2u);  // GenerateRig + GetModel
  for (const std::string& a : seen) EXPECT_EQ(a, "Bearer s3cret");

  FaceTuneClient anonymous(stub.get(), Raw());
  ASSERT_TRUE(anonymous.ListModels().ok());
  EXPECT_EQ(proxy.service.authorizations().back(), "<none>");
}

// --------------------------------------------------------------------------
// Channels and balancing

TEST(ChannelTest, LbPolicyFollowsTheTarget) {
  ChannelOptions o;
  o.target = "dns:///facetune-headless.default.svc.cluster.local:8080";
  EXPECT_EQ(*ResolveLbPolicy(o), "round_robin");
  o.target = "localhost:8080";
  EXPECT_EQ(*ResolveLbPolicy(o), "pick_first");
  o.lb = "round_robin";
  EXPECT_EQ(*ResolveLbPolicy(o), "round_robin");
  o.lb = "random";
  EXPECT_EQ(ResolveLbPolicy(o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ChannelTest, TlsFilesAreCheckedAndNamed) {
  ChannelOptions o;
  o.ca_file = "/nonexistent/ca.pem";
  auto c = MakeCredentials(o);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(c.status().message(), HasSubstr("/nonexistent/ca.pem"));
  o.ca_file.clear();
  o.cert_file = "/tmp/cert.pem";
  EXPECT_EQ(MakeCredentials(o).status().code(),
            absl::StatusCode::kInvalidArgument);
  ChannelOptions plain;
  EXPECT_TRUE(MakeCredentials(plain).ok());
}

TEST_F(ClientTest, RoundRobinSpreadsCallsOverEveryAddress) {
  Proxy a(backend_->target, 0), b(backend_->target, 0);
  ChannelOptions o;
  o.target = absl::StrCat("ipv4:127.0.0.1:", a.port, ",127.0.0.1:", b.port);
  o.lb = "round_robin";
  auto channel = MakeChannel(o);
  ASSERT_TRUE(channel.ok());
  auto stub = v1::FaceTune::NewStub(*channel);
  ClientOptions co = Raw();
  co.retry.retries = 3;
  co.retry.initial_backoff_seconds = 0.05;
  FaceTuneClient client(stub.get(), co);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(client.ListModels().ok());
  EXPECT_GE(a.service.calls(), 5);
  EXPECT_GE(b.service.calls(), 5);
  EXPECT_EQ(a.service.calls() + b.service.calls(), 20);

  // pick_first: every call to one of them.
  Proxy c(backend_->target, 0), d(backend_->target, 0);
  o.target = absl::StrCat("ipv4:127.0.0.1:", c.port, ",127.0.0.1:", d.port);
  o.lb = "pick_first";
  auto first = MakeChannel(o);
  ASSERT_TRUE(first.ok());
  auto first_stub = v1::FaceTune::NewStub(*first);
  FaceTuneClient first_client(first_stub.get(), co);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(first_client.ListModels().ok());
  EXPECT_EQ(std::max(c.service.calls(), d.service.calls()), 10);
}

TEST_F(ClientTest, MutualTlsAndBearerToken) {
  const std::string pki_dir = Path("pki");
  fs::create_directories(pki_dir);
  server::testing::TestPki pki;
  ASSERT_TRUE(server::testing::MakeTestPki(pki_dir, &pki));
  server::TlsOptions tls;
  tls.cert_chain_pem = server::testing::ReadFileOrDie(pki.server_cert);
  tls.private_key_pem = server::testing::ReadFileOrDie(pki.server_key);
  tls.client_ca_pem = server::testing::ReadFileOrDie(pki.ca_cert);
  tls.require_client_cert = true;
  Backend secure("127.0.0.1:0", tls, "t0ken");

  ChannelOptions o;
  o.target = absl::StrCat("localhost:", secure.server->port());
  o.ca_file = pki.ca_cert;
  o.cert_file = pki.client_cert;
  o.key_file = pki.client_key;
  auto channel = MakeChannel(o);
  ASSERT_TRUE(channel.ok()) << channel.status();
  auto stub = v1::FaceTune::NewStub(*channel);
  ClientOptions co = Raw();
  co.token = "t0ken";
  FaceTuneClient client(stub.get(), co);
  TransferCommand c;
  c.input = WriteFace(1, "face.obj");
  c.output = Path("out.obj");
  c.expression = "smile";
  ASSERT_TRUE(RunTransfer(client, c).ok());
  EXPECT_EQ(ReadBack(c.output).num_vertices(), 6706);

  // Without the token: UNAUTHENTICATED, not retried.
  co.token.clear();
  co.retry.retries = 3;
  FaceTuneClient anonymous(stub.get(), co);
  auto r = anonymous.ListModels();
  EXPECT_EQ(r.status().code(), absl::StatusCode::kUnauthenticated)
      << r.status();
  EXPECT_EQ(anonymous.attempts(), 1);

  // Without a client certificate the handshake fails.
  ChannelOptions no_cert = o;
  no_cert.cert_file.clear();
  no_cert.key_file.clear();
  auto plain_channel = MakeChannel(no_cert);
  ASSERT_TRUE(plain_channel.ok());
  auto plain_stub = v1::FaceTune::NewStub(*plain_channel);
  co.token = "t0ken";
  co.retry.retries = 0;
  FaceTuneClient no_cert_client(plain_stub.get(), co);
  EXPECT_EQ(no_cert_client.ListModels().status().code(),
            absl::StatusCode::kUnavailable);
}

TEST_F(ClientTest, DnsTargetWithRoundRobinReachesTheServer) {
  ChannelOptions o;
  o.target = absl::StrCat("dns:///127.0.0.1:", backend_->server->port());
  auto channel = MakeChannel(o);
  ASSERT_TRUE(channel.ok());
  auto stub = v1::FaceTune::NewStub(*channel);
  ClientOptions co = Raw();
  co.retry.retries = 3;
  co.retry.initial_backoff_seconds = 0.05;
  FaceTuneClient client(stub.get(), co);
  const auto r = client.ListModels();
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->models_size(), 2);
}

// --------------------------------------------------------------------------
// Batch

TEST_F(ClientTest, BatchJobsFileWithAFailingJob) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  WriteFace(3, "c.obj");
  std::ofstream(Path("jobs.csv")) << "input,output,expression,alpha\n"
                                  << "# comment\n"
                                  << "a.obj,out/a.ply,smile,\n"
                                  << "b.obj,out/b.obj,no_such_class,\n"
                                  << "\n"
                                  << "c.obj,\"out/sub dir/c.drc\",,0.5\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.jobs_file = Path("jobs.csv");
  o.defaults.expression = "jaw_open";
  o.concurrency = 2;
  o.output_options.position_bits = 0;
  std::ostringstream progress;
  auto summary = RunBatch(client, o, progress);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->total, 3);
  EXPECT_EQ(summary->ok, 2);
  EXPECT_EQ(summary->failed, 1);
  EXPECT_EQ(summary->skipped, 0);
  ASSERT_EQ(summary->failures.size(), 1u);
  EXPECT_EQ(summary->failures[0].origin, Path("jobs.csv") + ":4");
  EXPECT_EQ(summary->failures[0].status.code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(summary->failures[0].status.message(),
              HasSubstr("no_such_class"));

  auto smile = model().Transfer({Faces()[1]}, StyleFromClass{"smile"});
  auto jaw = model().Transfer({Faces()[3]}, StyleFromClass{"jaw_open"}, 0.5f);
  ASSERT_TRUE(smile.ok() && jaw.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("out/a.ply")).positions, (*smile)[0]),
            kRawMm);
  EXPECT_LT(MaxDiff(ReadBack(Path("out/sub dir/c.drc")).positions, (*jaw)[0]),
            kWireMm);
  EXPECT_FALSE(fs::exists(Path("out/b.obj")));

  // Plain progress lines, one per job.
  EXPECT_THAT(progress.str(), HasSubstr("[3/3]"));
  EXPECT_THAT(progress.str(), HasSubstr("FAILED " + Path("jobs.csv") + ":4"));
  std::ostringstream printed;
  PrintBatchSummary(*summary, printed);
  EXPECT_THAT(printed.str(),
              HasSubstr("batch transfer: 3 jobs: 2 ok, 1 failed, 0 skipped"));
  EXPECT_THAT(printed.str(), HasSubstr("FAILED " + Path("jobs.csv") + ":4 (" +
                                       Path("b.obj") + "): NOT_FOUND"));
}

TEST_F(ClientTest, BatchSkipExistingResumes) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  std::ofstream(Path("jobs.jsonl"))
      << R"({"input": "a.obj", "output": "out/a.obj"})"
      << "\n"
      << R"({"input": "b.obj", "output": "out/b.obj", "neutral_face": "a.obj"})"
      << "\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.rpc = BatchRpc::kNeutralize;
  o.jobs_file = Path("jobs.jsonl");
  o.progress = ProgressStyle::kNone;
  auto first = RunBatch(client, o, std::cerr);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->ok, 2);
  const auto mtime = fs::last_write_time(Path("out/a.obj"));

  // Everything done: nothing is called or rewritten.
  o.skip_existing = true;
  fs::remove(Path("out/b.obj"));
  std::ostringstream lines;
  o.progress = ProgressStyle::kLines;
  auto second = RunBatch(client, o, lines);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->skipped, 1);
  EXPECT_EQ(second->ok, 1);
  EXPECT_EQ(fs::last_write_time(Path("out/a.obj")), mtime);
  EXPECT_TRUE(fs::exists(Path("out/b.obj")));
  EXPECT_THAT(lines.str(), HasSubstr("skipped " + Path("a.obj")));

  auto third = RunBatch(client, o, lines);
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->skipped, 2);
  EXPECT_EQ(third->ok, 0);

  // Without the flag they run again.
  o.skip_existing = false;
  auto fourth = RunBatch(client, o, lines);
  ASSERT_TRUE(fourth.ok());
  EXPECT_EQ(fourth->ok, 2);
}

TEST_F(ClientTest, BatchInputsDirectoryAndGlob) {
  fs::create_directories(Path("in"));
  WriteFace(1, "in/a.obj");
  WriteFace(2, "in/b.ply");
  std::ofstream(Path("in/notes.txt")) << "not a mesh";
  FaceTuneClient client = MakeClient();

  BatchOptions rig;
  rig.rpc = BatchRpc::kRig;
  rig.inputs = Path("in");
  rig.output_dir = Path("rigs");
  rig.defaults.expressions = {"smile", "jaw_open"};
  rig.progress = ProgressStyle::kNone;
  auto r = RunBatch(client, rig, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 2);
  EXPECT_EQ(r->failed, 0);
  EXPECT_TRUE(fs::exists(Path("rigs/a/rig.json")));
  EXPECT_TRUE(fs::exists(Path("rigs/b/jaw_open.obj")));
  EXPECT_FALSE(fs::exists(Path("rigs/b/neutral.obj")));
  // Resume: the rig.json marks a rig done.
  rig.skip_existing = true;
  fs::remove(Path("rigs/b/rig.json"));
  r = RunBatch(client, rig, std::cerr);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->skipped, 1);
  EXPECT_EQ(r->ok, 1);

  BatchOptions enc;
  enc.rpc = BatchRpc::kEncode;
  enc.inputs = Path("in") + "/*.obj";
  enc.output_dir = Path("codes");
  enc.progress = ProgressStyle::kNone;
  r = RunBatch(client, enc, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->total, 1);
  auto codes = ReadCodesFile(Path("codes/a.json"));
  ASSERT_TRUE(codes.ok()) << codes.status();
  EXPECT_EQ(codes->codes[0].style_size(), model().style_dim());

  BatchOptions tr;
  tr.inputs = Path("in");
  tr.output_dir = Path("drc");
  tr.format = "drc";
  tr.defaults.style_mesh = Path("in/a.obj");
  tr.progress = ProgressStyle::kNone;
  r = RunBatch(client, tr, std::cerr);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 2);
  EXPECT_EQ(ReadBack(Path("drc/b.drc")).num_vertices(), 6706);

  tr.inputs = Path("in") + "/*.nothing";
  EXPECT_EQ(RunBatch(client, tr, std::cerr).status().code(),
            absl::StatusCode::kNotFound);
}

TEST_F(ClientTest, BatchRetriesAndCountsThem) {
  WriteFace(1, "a.obj");
  WriteFace(2, "b.obj");
  WriteFace(3, "c.obj");
  Proxy proxy(backend_->target, /*failures=*/3);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  ClientOptions co = Raw();
  co.retry.retries = 4;
  co.retry.initial_backoff_seconds = 0.01;
  FaceTuneClient client(stub.get(), co);
  BatchOptions o;
  o.inputs = tmp_.string();
  o.output_dir = Path("out");
  o.defaults.expression = "smile";
  o.concurrency = 3;
  o.progress = ProgressStyle::kBar;
  std::ostringstream bar;
  auto r = RunBatch(client, o, bar);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->ok, 3);
  EXPECT_EQ(r->failed, 0);
  EXPECT_EQ(r->retries, 3);
  EXPECT_THAT(bar.str(), HasSubstr("\r\033[K["));
  EXPECT_THAT(bar.str(), HasSubstr("3/3  ok 3  failed 0  skipped 0"));
  EXPECT_THAT(bar.str(), HasSubstr("ETA 0:00"));
}

TEST_F(ClientTest, BatchTransfersAChangeWithTheStylesNeutral) {
  WriteFace(1, "a.obj");
  WriteFace(4, "s.obj");
  WriteFace(6, "s_rest.obj");
  std::ofstream(Path("change.jsonl"))
      << R"({"input": "a.obj", "output": "out.obj", "style_mesh": "s.obj", )"
      << R"("style_neutral": "s_rest.obj"})"
      << "\n";
  FaceTuneClient client = MakeClient();
  BatchOptions o;
  o.jobs_file = Path("change.jsonl");
  o.progress = ProgressStyle::kNone;
  o.output_options.position_bits = 0;
  auto summary = RunBatch(client, o, std::cerr);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->ok, 1);
  auto want =
      model().Transfer({Faces()[1]}, StyleFromChange{Faces()[4], Faces()[6]});
  ASSERT_TRUE(want.ok());
  EXPECT_LT(MaxDiff(ReadBack(Path("out.obj")).positions, (*want)[0]), kRawMm);
}

TEST_F(ClientTest, BatchRejectsBadJobsBeforeCallingAnything) {
  WriteFace(1, "a.obj");
  Proxy proxy(backend_->target, 0);
  auto stub = v1::FaceTune::NewStub(Connect(proxy.target));
  FaceTuneClient client(stub.get(), Raw());
  BatchOptions o;
  o.progress = ProgressStyle::kNone;

  std::ofstream(Path("dup.csv")) << "input,output,expression\n"
                                 << "a.obj,x.obj,smile\n"
                                 << "a.obj,./x.obj,smile\n";
  o.jobs_file = Path("dup.csv");
  auto r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("also the output of"));

  std::ofstream(Path("lonely.csv")) << "input,output,expression,style_neutral\n"
                                    << "a.obj,w.obj,smile,a.obj\n";
  o.jobs_file = Path("lonely.csv");
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("style_neutral"));

  std::ofstream(Path("nostyle.csv")) << "input,output\na.obj,y.obj\n";
  o.jobs_file = Path("nostyle.csv");
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(), HasSubstr("nostyle.csv:2"));
  EXPECT_EQ(proxy.service.calls(), 0);

  // An unknown model fails the whole batch up front (GetModel).
  std::ofstream(Path("ok.csv"))
      << "input,output,expression\na.obj,z.obj,smile\n";
  o.jobs_file = Path("ok.csv");
  o.model.name = "missing";
  r = RunBatch(client, o, std::cerr);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(fs::exists(Path("z.obj")));
}

TEST_F(ClientTest, JobsFilesParse) {
  std::ofstream(Path("j.csv"))
      << "Input, output ,expression,alpha,expressions,neutral_face,style_mesh\n"
      << "\"a, b.obj\",/abs/out.obj,smile,0.25,\"smile,jaw_open\",n.obj,\n"
      << "c.obj,d.obj,,,smile;jaw_open,,\"s \"\"q\"\".obj\"\n";
  auto jobs = ReadJobsFile(Path("j.csv"));
  ASSERT_TRUE(jobs.ok()) << jobs.status();
  ASSERT_EQ(jobs->size(), 2u);
  const BatchJob& a = (*jobs)[0];
  EXPECT_EQ(a.origin, Path("j.csv") + ":2");
  EXPECT_EQ(a.input, Path("a, b.obj"));
  EXPECT_EQ(a.output, "/abs/out.obj");
  EXPECT_EQ(a.expression, "smile");
  ASSERT_TRUE(a.alpha.has_value());
  EXPECT_FLOAT_EQ(*a.alpha, 0.25f);
  EXPECT_THAT(a.expressions, ::testing::ElementsAre("smile", "jaw_open"));
  EXPECT_EQ(a.neutral_face, Path("n.obj"));
  const BatchJob& c = (*jobs)[1];
  EXPECT_FALSE(c.alpha.has_value());
  EXPECT_THAT(c.expressions, ::testing::ElementsAre("smile", "jaw_open"));
  EXPECT_EQ(c.style_mesh, Path("s \"q\".obj"));

  std::ofstream(Path("j.jsonl"))
      << R"({"input": "a.obj", "output": "b.obj", "alpha": 2, "expressions": ["smile"]})"
      << "\n\n# skipped\n"
      << R"({"input": "c.obj", "output": "d.obj", "colour": "red"})"
      << "\n";
  auto bad = ReadJobsFile(Path("j.jsonl"));
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("j.jsonl:4"));
  EXPECT_THAT(bad.status().message(), HasSubstr("unknown key 'colour'"));

  std::ofstream(Path("k.csv")) << "input,output,colour\n";
  EXPECT_THAT(ReadJobsFile(Path("k.csv")).status().message(),
              HasSubstr("unknown column 'colour'"));
  std::ofstream(Path("m.csv")) << "input,output\na.obj\n";
  EXPECT_THAT(ReadJobsFile(Path("m.csv")).status().message(),
              HasSubstr("m.csv:2: needs an input and an output"));
  std::ofstream(Path("n.csv")) << "input,output,alpha\na.obj,b.obj,lots\n";
  EXPECT_THAT(ReadJobsFile(Path("n.csv")).status().message(),
              HasSubstr("not a finite number"));
  EXPECT_EQ(ReadJobsFile(Path("jobs.txt")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace facetune::client
