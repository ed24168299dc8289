#include "tests/client/client_test_fixture.h"

#include <chrono>
#include <limits>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/mesh/mesh_io.h"
#include "tests/core/model/test_model.h"

namespace facetune::client::testing {

namespace fs = std::filesystem;
using ::facetune::server::TlsOptions;
using ::facetune::server::testing::StartTestServerOrDie;
using ::facetune::server::testing::TestServerOptions;
using ::facetune::testing::IctTestModel;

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

namespace {

TestServerOptions BackendOptions(const std::string& address,
                                 const TlsOptions& tls,
                                 const std::string& token) {
  TestServerOptions o;
  o.server.address = address;
  o.server.service.workers = 2;
  o.server.service.bearer_token = token;
  o.server.tls = tls;
  return o;
}

}  // namespace

Backend::Backend(const std::string& address, const TlsOptions& tls,
                 const std::string& token)
    : TestServer(StartTestServerOrDie(BackendOptions(address, tls, token))) {}

std::shared_ptr<const FaceModel> Backend::Model(int64_t version) const {
  auto m = repo->Get("ict", version);
  EXPECT_TRUE(m.ok()) << m.status();
  return (*m)->model;
}

std::shared_ptr<grpc::Channel> Connect(const std::string& target) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 200);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(),
                                   args);
}

ProxyService::ProxyService(const std::string& backend, int failures,
                           grpc::StatusCode code)
    : backend_(v1::FaceTune::NewStub(Connect(backend))),
      failures_(failures),
      code_(code) {}

std::vector<std::string> ProxyService::authorizations() const {
  absl::MutexLock lock(&mu_);
  return authorizations_;
}

grpc::Status ProxyService::Before(grpc::ServerContext* context) {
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

grpc::Status ProxyService::Retarget(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<v1::RetargetResponse, v1::RetargetRequest>*
        stream) {
  if (grpc::Status s = Before(context); !s.ok()) return s;
  grpc::ClientContext forward;
  auto backend = backend_->Retarget(&forward);
  v1::RetargetRequest in;
  v1::RetargetResponse out;
  while (stream->Read(&in)) {
    if (!backend->Write(in) || !backend->Read(&out)) break;
    stream->Write(out);
  }
  backend->WritesDone();
  while (backend->Read(&out)) stream->Write(out);
  return backend->Finish();
}

Proxy::Proxy(const std::string& backend, int failures, grpc::StatusCode code)
    : service(backend, failures, code) {
  grpc::ServerBuilder b;
  b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  b.RegisterService(&service);
  server = b.BuildAndStart();
  EXPECT_NE(server, nullptr);
  target = absl::StrCat("127.0.0.1:", port);
}

Proxy::~Proxy() { server->Shutdown(); }

Backend* ClientTest::backend_ = nullptr;
std::shared_ptr<grpc::Channel>* ClientTest::channel_ = nullptr;
v1::FaceTune::Stub* ClientTest::stub_ = nullptr;

void ClientTest::SetUpTestSuite() {
  backend_ = new Backend();
  channel_ = new std::shared_ptr<grpc::Channel>(Connect(backend_->target));
  stub_ = v1::FaceTune::NewStub(*channel_).release();
}

void ClientTest::TearDownTestSuite() {
  delete stub_;
  delete channel_;
  delete backend_;
}

void ClientTest::SetUp() {
  tmp_ = fs::path(::testing::TempDir()) /
         absl::StrCat(
             "facetune-client-test-", getpid(), "-",
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(tmp_);
  fs::create_directories(tmp_);
}

void ClientTest::TearDown() { fs::remove_all(tmp_); }

std::string ClientTest::WriteFace(int i, const std::string& name) const {
  Mesh m;
  m.positions = Faces()[i];
  m.triangles = tmpl().triangles;
  const std::string path = (tmp_ / name).string();
  EXPECT_TRUE(WriteMesh(path, m).ok());
  return path;
}

ClientOptions ClientTest::Raw() {
  ClientOptions o;
  o.input_position_bits = 0;
  o.deadline_seconds = 120;
  return o;
}

}  // namespace facetune::client::testing
