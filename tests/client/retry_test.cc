// FaceTuneClient's deadlines, retries and bearer token (client/rpc_client.h)
// through proxy services in front of the real server library that fail on
// purpose (UNAVAILABLE, RESOURCE_EXHAUSTED, ...), delay calls, or record
// the authorization metadata; a server that starts late.
#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/client_test_fixture.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using ::facetune::client::testing::Backend;
using ::facetune::client::testing::ClientTest;
using ::facetune::client::testing::Connect;
using ::facetune::client::testing::FreePort;
using ::facetune::client::testing::Proxy;
using ::testing::HasSubstr;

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
  // GetModel for the template (the input is checked against it) failed
  // twice, then passed; Transfer; GetModel for the answer's concrete
  // version.
  EXPECT_EQ(proxy.service.calls(), 5);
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

}  // namespace
}  // namespace facetune::client
