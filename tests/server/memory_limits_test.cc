// Memory limits: the real facetune-server binary at its default limits
// (memory budget 384 MiB, gRPC quota 128 MiB, 16 in flight) under a burst of
// maximum-size requests (64 MiB meshes) and of batches at and beyond the
// batch limit (32, 33 and 128 faces), from 8 connections at once. Every call
// ends INVALID_ARGUMENT, RESOURCE_EXHAUSTED (the budget, or gRPC's quota
// refusing a stream), UNAVAILABLE (gRPC's quota closing a connection with
// GOAWAY) or OK; the server's peak RSS (VmHWM) grows by less than what a 1 GiB
// container leaves beside a served model, and the server still answers
// afterwards.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/limits.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/server/load_test_util.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::OwnConnection;
using ::facetune::server::testing::RunningServer;
using ::facetune::server::testing::SmileTransferRequest;
using ::facetune::server::testing::StartServerBinary;
using ::facetune::server::testing::TempRepository;

constexpr int kConnections = 8;
constexpr int kCallsPerConnection = 4;
constexpr std::chrono::seconds kCallDeadline(120);
// The deployment's container limit and the resident size of the server with
// one trained default bundle (docs/performance.md), MiB.
constexpr double kContainerMiB = 1024;
constexpr double kServedModelMiB = 318;

// A field of /proc/<pid>/status in MiB ("VmHWM", "VmRSS"); -1 if absent.
double ProcStatusMiB(pid_t pid, const std::string& field) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  std::string key;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(field + ":", 0) == 0) {
      return std::stod(line.substr(field.size() + 1)) / 1024;
    }
  }
  return -1;
}

// Transfer with one mesh of kMaxMeshBytes random bytes: the largest message
// the service takes.
v1::TransferRequest MaxSizeRequest() {
  v1::TransferRequest req = SmileTransferRequest();
  std::string bytes(kMaxMeshBytes, '\0');
  std::mt19937 rng(7);
  for (char& c : bytes) c = static_cast<char>(rng());
  req.mutable_contents(0)->set_draco(bytes);
  return req;
}

// The smile Transfer with `faces` copies of the template.
v1::TransferRequest BatchRequest(int faces) {
  v1::TransferRequest req = SmileTransferRequest();
  const v1::Mesh face = req.contents(0);
  for (int i = 1; i < faces; ++i) *req.add_contents() = face;
  return req;
}

TEST(ServerMemoryLimitsTest, BurstOfLargeCallsStaysBoundedAndAnswered) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  absl::StatusOr<RunningServer> started = StartServerBinary(
      FACETUNE_SERVER_BINARY, dir.root(), {"--threads", "1", "--workers", "2"},
      dir.root() + "/server.log");
  ASSERT_TRUE(started.ok()) << started.status();
  RunningServer& server = *started;
  const pid_t pid = server.process->pid();
  const double rss_before = ProcStatusMiB(pid, "VmRSS");
  ASSERT_GT(rss_before, 0);

  // Per connection: max-size requests and a batch just beyond the limit, at
  // it, or four times it (128 faces: ~700 MiB of working memory alone
  // without the limit).
  const std::vector<v1::TransferRequest> requests = {
      MaxSizeRequest(), BatchRequest(kMaxBatchFaces + 1),
      BatchRequest(kMaxBatchFaces), BatchRequest(4 * kMaxBatchFaces)};
  testing::CallCodes codes;
  std::vector<std::thread> threads;
  for (int c = 0; c < kConnections; ++c) {
    threads.emplace_back([&, c] {
      auto stub = v1::FaceTune::NewStub(OwnConnection(server.target));
      std::vector<std::thread> calls;
      for (int i = 0; i < kCallsPerConnection; ++i) {
        calls.emplace_back([&, i] {
          const v1::TransferRequest& req =
              requests[(c + i) % 4 == 3 ? 1 + (c % 3) : 0];
          grpc::ClientContext ctx;
          ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
          v1::TransferResponse r;
          codes.Add(stub->Transfer(&ctx, req, &r));
        });
      }
      for (std::thread& t : calls) t.join();
    });
  }
  for (std::thread& t : threads) t.join();

  ASSERT_TRUE(server.process->Alive()) << server.process->ExitedError();
  const double hwm = ProcStatusMiB(pid, "VmHWM");
  const std::string described = codes.Describe();
  std::printf("RSS before %.0f MiB, peak %.0f MiB\n%s", rss_before, hwm,
              described.c_str());
  EXPECT_EQ(codes.Count(grpc::StatusCode::OK) +
                codes.Count(grpc::StatusCode::INVALID_ARGUMENT) +
                codes.Count(grpc::StatusCode::RESOURCE_EXHAUSTED) +
                codes.Count(grpc::StatusCode::UNAVAILABLE),
            codes.Total())
      << described;
  EXPECT_GT(codes.Count(grpc::StatusCode::INVALID_ARGUMENT), 0) << described;
  EXPECT_LT(hwm, kContainerMiB);
  EXPECT_LT(hwm - rss_before, kContainerMiB - kServedModelMiB)
      << "the burst grew the server from " << rss_before << " to " << hwm
      << " MiB; with a served model's " << kServedModelMiB
      << " MiB that would not fit " << kContainerMiB << " MiB";

  // Still serving.
  auto stub = v1::FaceTune::NewStub(OwnConnection(server.target));
  grpc::ClientContext ctx;
  v1::TransferResponse r;
  const grpc::Status after = stub->Transfer(&ctx, SmileTransferRequest(), &r);
  EXPECT_TRUE(after.ok()) << after.error_message();
  EXPECT_EQ(server.process->Stop(), 0) << server.process->ExitedError();
}

}  // namespace
}  // namespace facetune::server
