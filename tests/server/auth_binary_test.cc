// The bearer token on the real facetune-server binary: given through
// FACETUNE_AUTH_TOKEN or --auth-token-file, it never shows in the server's
// output (start-up lines, failed calls, shutdown, --help, a rejected token),
// nor in the message a rejected call gets back; calls without it or with a
// wrong one that shares its prefix get UNAUTHENTICATED and are counted in
// /metrics as facetune_requests_total{code="UNAUTHENTICATED",rpc=...}.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/load_test_util.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/server_process.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::FreePort;
using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::Http;
using ::facetune::server::testing::PromSample;
using ::facetune::server::testing::ReadFileOrDie;
using ::facetune::server::testing::SmileTransferRequest;
using ::facetune::server::testing::TempRepository;
using ::facetune::testing::ServerProcess;
using ::facetune::testing::ServerProcessOptions;
using ::testing::HasSubstr;
using ::testing::Not;

using Env = std::vector<std::pair<std::string, std::string>>;

// The right token and a wrong one with the same first 17 characters; no
// piece of either (the shared prefix, each tail) may be shown.
constexpr char kPrefix[] = "ft-secret-prefix-";
constexpr char kRightTail[] = "R3alTail9x7Q";
constexpr char kWrongTail[] = "Wr0ngTail4kZ";
const std::string kToken = std::string(kPrefix) + kRightTail;
const std::string kWrong = std::string(kPrefix) + kWrongTail;

// Fails the test for each piece of a token found in `text`.
void ExpectNoSecret(const std::string& text, const std::string& where) {
  for (const std::string& secret :
       {kToken, kWrong, std::string(kPrefix), std::string(kRightTail),
        std::string(kWrongTail)}) {
    EXPECT_THAT(text, Not(HasSubstr(secret)))
        << where << " shows \"" << secret << "\"";
  }
}

// FACETUNE_SERVER_BINARY with `args` and `env`, stdout and stderr into
// `log`; null (and a failure) when it cannot be spawned.
std::unique_ptr<ServerProcess> Spawn(std::vector<std::string> args, Env env,
                                     const std::string& log) {
  ServerProcessOptions o;
  o.binary = FACETUNE_SERVER_BINARY;
  o.args = std::move(args);
  o.env = std::move(env);
  o.log_path = log;
  auto p = ServerProcess::Start(o);
  EXPECT_TRUE(p.ok()) << p.status();
  return p.ok() ? *std::move(p) : nullptr;
}

grpc::Status ListModels(v1::FaceTune::Stub& stub, const std::string& token,
                        bool send_token = true) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  if (send_token) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::ListModelsResponse r;
  return stub.ListModels(&ctx, {}, &r);
}

// The real server with the token given by `args` / `env`; three ListModels
// (no token, the wrong one, the right one) and a Transfer with the wrong
// one; then /metrics, SIGTERM and the log.
void CheckTokenSecretAndCounted(const TempRepository& dir,
                                std::vector<std::string> args, Env env) {
  const int port = FreePort(), metrics_port = FreePort();
  const std::string log = dir.root() + "/server.log";
  args.insert(args.end(), {"--host", "127.0.0.1", "--port",
                           std::to_string(port), "--health-port", "0",
                           "--metrics-port", std::to_string(metrics_port),
                           "--model-repository", dir.root() + "/models",
                           "--threads", "1", "--reload-seconds", "0"});
  const std::unique_ptr<ServerProcess> server =
      Spawn(std::move(args), std::move(env), log);
  ASSERT_NE(server, nullptr);
  ASSERT_TRUE(server->WaitListening(port, 60).ok()) << server->ExitedError();
  const auto channel = grpc::CreateChannel(absl::StrCat("127.0.0.1:", port),
                                           grpc::InsecureChannelCredentials());
  const auto ready_by =
      std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (HealthStatus(channel, "facetune.v1.FaceTune",
                      std::chrono::seconds(2)) != 1) {
    ASSERT_LT(std::chrono::steady_clock::now(), ready_by) << "not ready";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  auto stub = v1::FaceTune::NewStub(channel);

  const grpc::Status none = ListModels(*stub, "", /*send_token=*/false);
  const grpc::Status wrong = ListModels(*stub, kWrong);
  grpc::Status wrong_transfer;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::seconds(30));
    ctx.AddMetadata("authorization", "Bearer " + kWrong);
    v1::TransferResponse r;
    wrong_transfer = stub->Transfer(&ctx, SmileTransferRequest(), &r);
  }
  const grpc::Status right = ListModels(*stub, kToken);
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(wrong.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(wrong_transfer.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(right.ok()) << right.error_message();
  for (const grpc::Status& s : {none, wrong, wrong_transfer}) {
    ExpectNoSecret(s.error_message(), "a call's error message");
  }

  const testing::HttpResponse metrics = Http(metrics_port, "GET", "/metrics");
  ASSERT_EQ(metrics.status, 200) << metrics.headers;
  auto sample = [&](const char* code, const char* rpc) {
    return PromSample(metrics.body,
                      absl::StrCat("facetune_requests_total{code=\"", code,
                                   "\",rpc=\"", rpc, "\"}"));
  };
  EXPECT_EQ(sample("UNAUTHENTICATED", "ListModels"), 2);
  EXPECT_EQ(sample("UNAUTHENTICATED", "Transfer"), 1);
  EXPECT_EQ(sample("OK", "ListModels"), 1);
  EXPECT_TRUE(std::isnan(sample("OK", "Transfer")));
  ExpectNoSecret(metrics.body, "/metrics");

  EXPECT_EQ(server->Stop(), 0);  // SIGTERM -> exit 0
  const std::string text = ReadFileOrDie(log);
  // The log is the real one: start-up, listening and shutdown lines.
  EXPECT_THAT(text, HasSubstr("facetune-server starting"));
  EXPECT_THAT(text, HasSubstr("bearer-token auth on"));
  EXPECT_THAT(text, HasSubstr("received SIGTERM"));
  ExpectNoSecret(text, "the server's log");
}

TEST(ServerAuthBinaryTest, TokenFromTheEnvironmentIsNeverShownFailuresCounted) {
  TempRepository dir;
  dir.AddModel("models/ict", 1);
  CheckTokenSecretAndCounted(dir, {}, {{"FACETUNE_AUTH_TOKEN", kToken}});
}

TEST(ServerAuthBinaryTest, TokenFromAFileIsNeverShownFailuresCounted) {
  TempRepository dir;
  dir.AddModel("models/ict", 1);
  const std::string file = dir.AddFile("token", kToken + "\n");
  CheckTokenSecretAndCounted(dir, {"--auth-token-file", file}, {});
}

// --help with a token set both ways, and start-ups that reject the token
// (both ways at once; one with a space in it), say nothing of it.
TEST(ServerAuthBinaryTest, HelpAndRejectedTokensDoNotShowIt) {
  TempRepository dir;
  const std::string file = dir.AddFile("token", kToken + "\n");
  const std::string log = dir.root() + "/out.log";
  const Env env = {{"FACETUNE_AUTH_TOKEN", kToken}};
  {
    auto help = Spawn({"--auth-token-file", file, "--help"}, env, log);
    ASSERT_NE(help, nullptr);
    EXPECT_EQ(help->Wait(), 0);
    const std::string text = ReadFileOrDie(log);
    EXPECT_THAT(text, HasSubstr("--auth-token-file"));
    EXPECT_THAT(text, HasSubstr("FACETUNE_AUTH_TOKEN"));
    ExpectNoSecret(text, "--help");
  }
  const std::vector<std::string> serve = {"--host",
                                          "127.0.0.1",
                                          "--port",
                                          "0",
                                          "--health-port",
                                          "0",
                                          "--metrics-port",
                                          "0",
                                          "--model-repository",
                                          dir.root()};
  {
    std::vector<std::string> args = serve;
    args.insert(args.end(), {"--auth-token-file", file});
    auto both = Spawn(args, env, log);
    ASSERT_NE(both, nullptr);
    EXPECT_EQ(both->Wait(), 1);
    const std::string text = ReadFileOrDie(log);
    EXPECT_THAT(text, HasSubstr("set one"));
    ExpectNoSecret(text, "the log of a start with the token set twice");
  }
  {
    auto spaced = Spawn(
        serve,
        {{"FACETUNE_AUTH_TOKEN", std::string(kPrefix) + " " + kRightTail}},
        log);
    ASSERT_NE(spaced, nullptr);
    EXPECT_EQ(spaced->Wait(), 1);
    const std::string text = ReadFileOrDie(log);
    EXPECT_THAT(text, HasSubstr("whitespace"));
    ExpectNoSecret(text, "the log of a start with a token holding a space");
  }
}

}  // namespace
}  // namespace facetune::server
