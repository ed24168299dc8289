// Drain under load: the real facetune-server binary on loopback, 8 callers
// (each its own channel and TCP connection) calling Transfer in a loop with
// long deadlines, SIGTERM while they run. Every call the server admitted
// finishes (OK); every call it will not run gets UNAVAILABLE, which clients
// retry on another replica; readiness goes NOT_SERVING first; the process
// exits 0. Three trials.
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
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
using ::facetune::server::testing::TempRepository;
using ::facetune::testing::ServerProcess;
using ::facetune::testing::ServerProcessOptions;

constexpr int kCallers = 8;
constexpr int kTrials = 3;
constexpr std::chrono::seconds kCallDeadline(30);
constexpr std::chrono::milliseconds kLoadBeforeSigterm(300);
constexpr std::chrono::seconds kStartLimit(30);
constexpr std::chrono::seconds kProbeDeadline(2);

// The template as a positions-only Draco mesh, styled "smile".
v1::TransferRequest SmileRequest() {
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  Mesh face;
  face.positions =
      facetune::testing::IctTestModel().contents.template_mesh.positions;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  req.add_contents()->set_draco(*EncodeDraco(face, o));
  req.mutable_style()->set_expression("smile");
  return req;
}

// Status codes of every call of a trial, and the message of the first call
// of each code.
struct CallCodes {
  std::mutex mu;
  std::map<grpc::StatusCode, int> counts;
  std::map<grpc::StatusCode, std::string> first_message;

  void Add(const grpc::Status& s) {
    std::lock_guard<std::mutex> lock(mu);
    ++counts[s.error_code()];
    first_message.emplace(s.error_code(), s.error_message());
  }
  std::string Describe() {
    std::lock_guard<std::mutex> lock(mu);
    std::ostringstream out;
    for (const auto& [code, n] : counts) {
      out << "  code " << code << ": " << n << " call(s), e.g. \""
          << first_message[code] << "\"\n";
    }
    return out.str();
  }
  int Count(grpc::StatusCode code) {
    std::lock_guard<std::mutex> lock(mu);
    const auto it = counts.find(code);
    return it == counts.end() ? 0 : it->second;
  }
};

// One caller: its own channel (a local subchannel pool, so its own TCP
// connection), Transfer after Transfer until a call fails or `stop` is set.
void CallInALoop(const std::string& target, const v1::TransferRequest& req,
                 const std::atomic<bool>& stop, CallCodes* codes) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto channel = grpc::CreateCustomChannel(
      target, grpc::InsecureChannelCredentials(), args);
  auto stub = v1::FaceTune::NewStub(channel);
  while (!stop.load()) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
    v1::TransferResponse r;
    const grpc::Status s = stub->Transfer(&ctx, req, &r);
    codes->Add(s);
    if (!s.ok()) return;
  }
}

// Starts the server, loads it with kCallers callers, sends SIGTERM and
// checks the exit code and every call's code.
void DrainUnderLoad(int trial) {
  SCOPED_TRACE(absl::StrCat("trial ", trial));
  TempRepository dir;
  dir.AddModel("ict", 1);
  const int port = FreePort();
  ServerProcessOptions o;
  o.binary = FACETUNE_SERVER_BINARY;
  o.args = {"--host",
            "127.0.0.1",
            "--port",
            std::to_string(port),
            "--model-repository",
            dir.root(),
            "--threads",
            "1",
            "--workers",
            "2",
            "--max-inflight",
            "16",
            "--drain-seconds",
            "10"};
  o.log_path = dir.root() + "/server.log";
  absl::StatusOr<std::unique_ptr<ServerProcess>> started =
      ServerProcess::Start(o);
  ASSERT_TRUE(started.ok()) << started.status();
  ServerProcess& server = **started;
  ASSERT_TRUE(server.WaitListening(port, kStartLimit.count()).ok());
  const std::string target = absl::StrCat("127.0.0.1:", port);
  auto probe = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
  // The port listens a moment before the health service knows the name.
  const auto ready_by = std::chrono::steady_clock::now() + kStartLimit;
  while (HealthStatus(probe, "facetune.v1.FaceTune", kProbeDeadline) != 1 &&
         std::chrono::steady_clock::now() < ready_by) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(HealthStatus(probe, "facetune.v1.FaceTune", kProbeDeadline), 1);

  const v1::TransferRequest req = SmileRequest();
  std::atomic<bool> stop{false};
  CallCodes codes;
  std::vector<std::thread> callers;
  for (int i = 0; i < kCallers; ++i) {
    callers.emplace_back(CallInALoop, target, std::cref(req), std::cref(stop),
                         &codes);
  }
  std::this_thread::sleep_for(kLoadBeforeSigterm);
  const int ok_before = codes.Count(grpc::StatusCode::OK);
  ASSERT_EQ(kill(server.pid(), SIGTERM), 0);
  // Readiness goes NOT_SERVING before the server stops answering.
  bool saw_not_serving = false;
  while (!saw_not_serving && server.Alive()) {
    saw_not_serving =
        HealthStatus(probe, "facetune.v1.FaceTune", kProbeDeadline) == 2;
  }
  const int exit_code = server.Wait();
  stop.store(true);
  for (std::thread& t : callers) t.join();

  const std::string counts = codes.Describe();
  EXPECT_EQ(exit_code, 0) << server.ExitedError();
  EXPECT_TRUE(saw_not_serving) << "readiness never went NOT_SERVING";
  EXPECT_GT(ok_before, 0) << "no call finished before SIGTERM:\n" << counts;
  int total = 0;
  {
    std::lock_guard<std::mutex> lock(codes.mu);
    for (const auto& [code, n] : codes.counts) total += n;
  }
  EXPECT_EQ(codes.Count(grpc::StatusCode::OK) +
                codes.Count(grpc::StatusCode::UNAVAILABLE),
            total)
      << "calls ended with codes other than OK and UNAVAILABLE:\n"
      << counts;
  std::printf("trial %d: %d call(s), %d OK before SIGTERM\n%s", trial, total,
              ok_before, counts.c_str());
}

TEST(ServerDrainTest, SigtermUnderLoadFinishesAdmittedCallsAndRefusesTheRest) {
  for (int trial = 1; trial <= kTrials; ++trial) {
    DrainUnderLoad(trial);
    if (::testing::Test::HasFatalFailure()) return;
  }
}

}  // namespace
}  // namespace facetune::server
