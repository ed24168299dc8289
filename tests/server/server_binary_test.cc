// End to end: the real facetune-server binary on loopback ports, configured
// through the environment (deploy/README.md's contract), with a real bundle:
// health transitions, a Transfer, hot reload, /metrics scraped over TCP from
// the process that has libtorch, OpenBLAS and glog loaded (where
// prometheus-cpp's civetweb Exposer cannot start its threads), bearer-token
// auth, TLS and mTLS from files, SIGTERM -> exit 0.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/server_process.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::FreePort;
using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::Http;
using ::facetune::server::testing::PromSample;
using ::facetune::server::testing::TempRepository;
using ::facetune::testing::ServerProcess;
using ::facetune::testing::ServerProcessOptions;

// Health checks poll a starting server: a short deadline per check.
constexpr std::chrono::milliseconds kHealthDeadline = std::chrono::seconds(2);

// FACETUNE_SERVER_BINARY with `args`, configured through `env`; its output
// goes to the test's.
std::unique_ptr<ServerProcess> StartServer(
    std::vector<std::string> args,
    std::vector<std::pair<std::string, std::string>> env = {}) {
  ServerProcessOptions o;
  o.binary = FACETUNE_SERVER_BINARY;
  o.args = std::move(args);
  o.env = std::move(env);
  absl::StatusOr<std::unique_ptr<ServerProcess>> server =
      ServerProcess::Start(o);
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

bool WaitFor(const std::function<bool()>& f, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return f();
}

v1::TransferRequest SmileRequest() {
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  Mesh face;
  face.positions = facetune::testing::IctTestModel().faces[1];
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  req.add_contents()->set_draco(*EncodeDraco(face, o));
  req.mutable_style()->set_expression("smile");
  return req;
}

constexpr char kToken[] = "binary-test-token";

TEST(ServerBinaryTest, HealthTransferReloadMetricsAuthAndSigterm) {
  TempRepository dir;
  const int port = FreePort(), health_port = FreePort(),
            metrics_port = FreePort();
  const std::unique_ptr<ServerProcess> server =
      StartServer({"--host", "127.0.0.1", "--reload-seconds", "1"},
                  {{"FACETUNE_PORT", std::to_string(port)},
                   {"FACETUNE_HEALTH_PORT", std::to_string(health_port)},
                   {"FACETUNE_MODEL_REPOSITORY", dir.root()},
                   {"FACETUNE_THREADS", "1"},
                   {"FACETUNE_MAX_INFLIGHT", "4"},
                   {"FACETUNE_DRAIN_SECONDS", "5"},
                   {"FACETUNE_METRICS_PORT", std::to_string(metrics_port)},
                   {"FACETUNE_AUTH_TOKEN", kToken}});
  ASSERT_NE(server, nullptr);
  auto health = grpc::CreateChannel(absl::StrCat("127.0.0.1:", health_port),
                                    grpc::InsecureChannelCredentials());
  auto main_channel = grpc::CreateChannel(absl::StrCat("127.0.0.1:", port),
                                          grpc::InsecureChannelCredentials());
  // Alive, not ready: the repository is empty.
  EXPECT_TRUE(
      WaitFor([&] { return HealthStatus(health, "", kHealthDeadline) == 1; },
              std::chrono::seconds(30)));
  EXPECT_EQ(HealthStatus(health, "facetune.v1.FaceTune", kHealthDeadline), 2);
  EXPECT_EQ(HealthStatus(main_channel, "facetune.v1.FaceTune", kHealthDeadline),
            2);

  // Publish a model: the poll picks it up. FACETUNE_TEST_BUNDLE (e.g. a
  // trained smoke bundle over the ICT template) replaces the untrained one.
  if (const char* bundle = std::getenv("FACETUNE_TEST_BUNDLE")) {
    std::ifstream in(bundle, std::ios::binary);
    ASSERT_TRUE(in.good()) << bundle;
    std::ostringstream bytes;
    bytes << in.rdbuf();
    dir.AddFile("ict/2/model.ftb.tmp", bytes.str());
    std::filesystem::rename(dir.root() + "/ict/2/model.ftb.tmp",
                            dir.root() + "/ict/2/model.ftb");
  } else {
    dir.AddModel("ict", 2);
  }
  EXPECT_TRUE(WaitFor(
      [&] {
        return HealthStatus(health, "facetune.v1.FaceTune", kHealthDeadline) ==
               1;
      },
      std::chrono::seconds(30)));

  // /metrics answers in this process (libtorch loaded) and knows the model.
  auto scrape = Http(metrics_port, "GET", "/metrics");
  ASSERT_EQ(scrape.status, 200) << scrape.headers;
  EXPECT_EQ(PromSample(scrape.body,
                       "facetune_model_info{name=\"ict\",version=\"2\"}"),
            1);
  EXPECT_GT(
      PromSample(scrape.body,
                 "facetune_model_load_seconds{name=\"ict\",version=\"2\"}"),
      0);
  const std::string ok_series =
      "facetune_requests_total{code=\"OK\",rpc=\"Transfer\"}";
  EXPECT_TRUE(std::isnan(PromSample(scrape.body, ok_series)));  // no call yet

  auto stub = v1::FaceTune::NewStub(main_channel);
  const v1::TransferRequest req = SmileRequest();
  v1::TransferResponse r;
  {
    grpc::ClientContext ctx;  // no token
    const grpc::Status s = stub->Transfer(&ctx, req, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED)
        << s.error_message();
  }
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", absl::StrCat("Bearer ", kToken));
  const grpc::Status s = stub->Transfer(&ctx, req, &r);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(r.model().version(), 2);
  ASSERT_EQ(r.meshes_size(), 1);
  EXPECT_TRUE(DecodeDracoWithTopology(
                  r.meshes(0).draco(),
                  facetune::testing::IctTestModel().contents.template_mesh)
                  .ok());

  scrape = Http(metrics_port, "GET", "/metrics");
  ASSERT_EQ(scrape.status, 200);
  const std::string& m = scrape.body;
  EXPECT_EQ(PromSample(m, ok_series), 1);
  EXPECT_EQ(PromSample(m,
                       "facetune_requests_total{code=\"UNAUTHENTICATED\","
                       "rpc=\"Transfer\"}"),
            1);
  EXPECT_EQ(PromSample(m,
                       "facetune_request_duration_seconds_bucket{rpc="
                       "\"Transfer\",le=\"+Inf\"}"),
            2);
  EXPECT_EQ(PromSample(m,
                       "facetune_request_duration_seconds_count{rpc="
                       "\"Transfer\"}"),
            2);
  EXPECT_GT(PromSample(m,
                       "facetune_request_duration_seconds_sum{rpc="
                       "\"Transfer\"}"),
            0);
  EXPECT_EQ(PromSample(m,
                       "facetune_mesh_received_bytes_total{rpc="
                       "\"Transfer\"}"),
            static_cast<double>(req.contents(0).draco().size()));
  EXPECT_EQ(PromSample(m,
                       "facetune_codec_duration_seconds_count{op="
                       "\"encode\"}"),
            1);
  EXPECT_EQ(PromSample(m, "facetune_inflight_requests"), 0);

  // SIGTERM -> exit 0 within 20 s.
  EXPECT_EQ(server->Stop(), 0);
}

// TLS with a required client certificate, configured from the environment;
// the health port stays plaintext.
TEST(ServerBinaryTest, MutualTlsFromTheEnvironment) {
  TempRepository dir;
  testing::TestPki pki;
  ASSERT_TRUE(testing::MakeTestPki(dir.root(), &pki));
  dir.AddModel("ict", 1);
  const int port = FreePort(), health_port = FreePort();
  const std::unique_ptr<ServerProcess> server =
      StartServer({"--host", "127.0.0.1"},
                  {{"FACETUNE_PORT", std::to_string(port)},
                   {"FACETUNE_HEALTH_PORT", std::to_string(health_port)},
                   {"FACETUNE_METRICS_PORT", "0"},
                   {"FACETUNE_MODEL_REPOSITORY", dir.root()},
                   {"FACETUNE_THREADS", "1"},
                   {"FACETUNE_TLS_CERT", pki.server_cert},
                   {"FACETUNE_TLS_KEY", pki.server_key},
                   {"FACETUNE_TLS_CLIENT_CA", pki.ca_cert},
                   {"FACETUNE_TLS_REQUIRE_CLIENT_CERT", "true"}});
  ASSERT_NE(server, nullptr);
  auto health = grpc::CreateChannel(absl::StrCat("127.0.0.1:", health_port),
                                    grpc::InsecureChannelCredentials());
  EXPECT_TRUE(WaitFor(
      [&] {
        return HealthStatus(health, "facetune.v1.FaceTune", kHealthDeadline) ==
               1;
      },
      std::chrono::seconds(30)));
  auto channel = [&](bool with_cert) {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = testing::ReadFileOrDie(pki.ca_cert);
    if (with_cert) {
      o.pem_cert_chain = testing::ReadFileOrDie(pki.client_cert);
      o.pem_private_key = testing::ReadFileOrDie(pki.client_key);
    }
    grpc::ChannelArguments args;
    args.SetSslTargetNameOverride("localhost");
    return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port),
                                     grpc::SslCredentials(o), args);
  };
  auto list = [](const std::shared_ptr<grpc::Channel>& ch) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::seconds(10));
    v1::ListModelsResponse r;
    return v1::FaceTune::NewStub(ch)->ListModels(&ctx, {}, &r);
  };
  const grpc::Status with_cert = list(channel(true));
  EXPECT_TRUE(with_cert.ok()) << with_cert.error_message();
  EXPECT_EQ(list(channel(false)).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_NE(list(grpc::CreateChannel(absl::StrCat("127.0.0.1:", port),
                                     grpc::InsecureChannelCredentials()))
                .error_code(),
            grpc::StatusCode::OK);
  EXPECT_EQ(server->Stop(), 0);  // SIGTERM -> exit 0 within 20 s
}

TEST(ServerBinaryTest, BadRepositoryExitsNonZero) {
  const std::unique_ptr<ServerProcess> server =
      StartServer({"--model-repository", "/nonexistent/facetune", "--port", "0",
                   "--health-port", "0"});
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(server->Wait(), 1);  // an exit code, not a signal
}

}  // namespace
}  // namespace facetune::server
