// Drain under load: the real facetune-server binary on loopback, 8 callers
// (each its own channel and TCP connection) calling Transfer in a loop with
// long deadlines, SIGTERM while they run. Every call the server admitted
// finishes (OK); every call it will not run gets UNAVAILABLE, which clients
// retry on another replica; readiness goes NOT_SERVING first; the process
// exits 0. Three trials.
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/server/load_test_util.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::Callers;
using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::RunningServer;
using ::facetune::server::testing::SmileTransferRequest;
using ::facetune::server::testing::StartServerBinary;
using ::facetune::server::testing::TempRepository;

constexpr int kCallers = 8;
constexpr int kTrials = 3;
constexpr std::chrono::seconds kCallDeadline(30);
constexpr std::chrono::milliseconds kLoadBeforeSigterm(300);
constexpr std::chrono::seconds kProbeDeadline(2);

// Starts the server, loads it with kCallers callers, sends SIGTERM and
// checks the exit code and every call's code.
void DrainUnderLoad(int trial) {
  SCOPED_TRACE(absl::StrCat("trial ", trial));
  TempRepository dir;
  dir.AddModel("ict", 1);
  absl::StatusOr<RunningServer> started =
      StartServerBinary(FACETUNE_SERVER_BINARY, dir.root(),
                        {"--threads", "1", "--workers", "2", "--max-inflight",
                         "16", "--drain-seconds", "10"},
                        dir.root() + "/server.log");
  ASSERT_TRUE(started.ok()) << started.status();
  RunningServer& server = *started;

  const v1::TransferRequest req = SmileTransferRequest();
  Callers callers(
      server.target, kCallers, [&req](int, v1::FaceTune::Stub& stub) {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
        v1::TransferResponse r;
        return stub.Transfer(&ctx, req, &r);
      });
  std::this_thread::sleep_for(kLoadBeforeSigterm);
  const int ok_before = callers.codes().Count(grpc::StatusCode::OK);
  ASSERT_EQ(kill(server.process->pid(), SIGTERM), 0);
  // Readiness goes NOT_SERVING before the server stops answering.
  bool saw_not_serving = false;
  while (!saw_not_serving && server.process->Alive()) {
    saw_not_serving =
        HealthStatus(server.probe, "facetune.v1.FaceTune", kProbeDeadline) == 2;
  }
  const int exit_code = server.process->Wait();
  callers.Stop();

  const std::string counts = callers.codes().Describe();
  EXPECT_EQ(exit_code, 0) << server.process->ExitedError();
  EXPECT_TRUE(saw_not_serving) << "readiness never went NOT_SERVING";
  EXPECT_GT(ok_before, 0) << "no call finished before SIGTERM:\n" << counts;
  const int total = callers.codes().Total();
  EXPECT_EQ(callers.codes().Count(grpc::StatusCode::OK) +
                callers.codes().Count(grpc::StatusCode::UNAVAILABLE),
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
