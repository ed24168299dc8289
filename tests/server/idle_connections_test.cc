// Many idle connections: 500 clients, each with its own TCP connection to
// the real facetune-server binary (connected, HTTP/2 settled, then silent;
// counted on the server's side with `ss`), while 4 callers run Transfer.
// Every call succeeds, the median call is not much slower than without the
// idle connections, and health checks still answer.
#include <grpcpp/grpcpp.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/server/load_test_util.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::OwnConnection;
using ::facetune::server::testing::RunningServer;
using ::facetune::server::testing::SmileTransferRequest;
using ::facetune::server::testing::StartServerBinary;
using ::facetune::server::testing::TempRepository;

constexpr int kIdleConnections = 500;
constexpr int kCallsPerRound = 60;
constexpr std::chrono::seconds kConnectLimit(10);
constexpr std::chrono::seconds kCallDeadline(10);

// Established TCP connections whose local port is `port`, by `ss`; -1 when
// ss cannot be run.
int EstablishedOn(int port) {
  const std::string cmd = absl::StrCat(
      "ss -Htn state established '( sport = :", port, " )' 2>/dev/null");
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  int lines = 0;
  for (int c; (c = std::fgetc(p)) != EOF;) lines += c == '\n';
  return pclose(p) == 0 ? lines : -1;
}

// The median latency of kCallsPerRound Transfers on one connection; -1 if
// one fails.
double MedianCallMs(const std::string& target) {
  auto stub = v1::FaceTune::NewStub(OwnConnection(target));
  const v1::TransferRequest req = SmileTransferRequest();
  std::vector<double> ms;
  for (int i = 0; i < kCallsPerRound; ++i) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
    v1::TransferResponse r;
    const auto start = std::chrono::steady_clock::now();
    const grpc::Status s = stub->Transfer(&ctx, req, &r);
    if (!s.ok()) {
      ADD_FAILURE() << "call " << i << ": " << s.error_code() << " "
                    << s.error_message();
      return -1;
    }
    ms.push_back(std::chrono::duration<double, std::milli>(
                     std::chrono::steady_clock::now() - start)
                     .count());
  }
  std::nth_element(ms.begin(), ms.begin() + ms.size() / 2, ms.end());
  return ms[ms.size() / 2];
}

TEST(ServerIdleConnectionsTest, FiveHundredIdleConnectionsDoNotStarveCalls) {
  // Each connection is a file descriptor here and in the server.
  rlimit nofile{};
  ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &nofile), 0);
  ASSERT_GE(nofile.rlim_max, static_cast<rlim_t>(kIdleConnections + 200))
      << "the hard limit on open files is too low for this test";
  nofile.rlim_cur = nofile.rlim_max;
  ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &nofile), 0);

  TempRepository dir;
  dir.AddModel("ict", 1);
  absl::StatusOr<RunningServer> started = StartServerBinary(
      FACETUNE_SERVER_BINARY, dir.root(), {"--threads", "1", "--workers", "2"},
      dir.root() + "/server.log");
  ASSERT_TRUE(started.ok()) << started.status();
  RunningServer& server = *started;
  const double baseline_ms = MedianCallMs(server.target);
  ASSERT_GT(baseline_ms, 0);

  std::vector<std::shared_ptr<grpc::Channel>> idle;
  for (int i = 0; i < kIdleConnections; ++i) {
    idle.push_back(OwnConnection(server.target));
    ASSERT_TRUE(idle.back()->WaitForConnected(std::chrono::system_clock::now() +
                                              kConnectLimit))
        << "idle connection " << i << " did not connect";
  }
  const int established = EstablishedOn(server.port);
  ASSERT_GE(established, kIdleConnections)
      << "ss saw " << established << " connections on port " << server.port;

  const double loaded_ms = MedianCallMs(server.target);
  ASSERT_GT(loaded_ms, 0);
  EXPECT_EQ(HealthStatus(server.probe, "facetune.v1.FaceTune",
                         std::chrono::seconds(1)),
            1);
  // Noisy machine: a generous bound that starvation (calls waiting on
  // connection handling) would still break.
  EXPECT_LE(loaded_ms, 3 * baseline_ms + 5)
      << "median Transfer " << loaded_ms << " ms with " << kIdleConnections
      << " idle connections, " << baseline_ms << " ms without";
  EXPECT_GE(EstablishedOn(server.port), kIdleConnections)
      << "the server dropped idle connections";
  std::printf(
      "%d established; median Transfer %.2f ms without, %.2f ms with "
      "%d idle connections\n",
      established, baseline_ms, loaded_ms, kIdleConnections);
  EXPECT_EQ(server.process->Stop(), 0) << server.process->ExitedError();
}

}  // namespace
}  // namespace facetune::server
