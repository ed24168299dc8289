// Metrics: MetricsEndpoint over real HTTP on loopback, and PrometheusTelemetry
// fed by the real service over real gRPC (calls by code, latency histogram,
// mesh bytes, codec times, in-flight, model info across a reload).
#include "server/prometheus_telemetry.h"

#include <arpa/inet.h>
#include <grpcpp/grpcpp.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/metrics_endpoint.h"
#include "server/model_repository.h"
#include "server/server.h"
#include "tests/core/model/test_model.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::Http;
using ::facetune::server::testing::PromSample;
using ::facetune::server::testing::StartTestServer;
using ::facetune::server::testing::TempRepository;
using ::facetune::server::testing::TestServerOptions;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

std::unique_ptr<MetricsEndpoint> StartEndpoint(
    MetricsEndpoint::Renderer render,
    std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  MetricsEndpointOptions o;
  o.host = "127.0.0.1";
  o.port = 0;
  o.io_timeout = timeout;
  auto e = MetricsEndpoint::Start(o, std::move(render));
  EXPECT_TRUE(e.ok()) << e.status();
  return e.ok() ? *std::move(e) : nullptr;
}

TEST(ServerMetricsEndpointTest, ServesTheRendererAtMetricsOnly) {
  std::atomic<int> renders{0};
  auto e = StartEndpoint([&] {
    ++renders;
    return std::string("facetune_test 1\n");
  });
  ASSERT_NE(e, nullptr);
  ASSERT_GT(e->port(), 0);

  auto r = Http(e->port(), "GET", "/metrics");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "facetune_test 1\n");
  EXPECT_THAT(r.headers, HasSubstr("Content-Type: text/plain; version=0.0.4"));
  EXPECT_THAT(r.headers, HasSubstr("Content-Length: 16"));
  EXPECT_EQ(Http(e->port(), "GET", "/metrics?x=1").status, 200);

  r = Http(e->port(), "HEAD", "/metrics");
  EXPECT_EQ(r.status, 200);
  EXPECT_THAT(r.body, IsEmpty());

  EXPECT_EQ(Http(e->port(), "GET", "/").status, 404);
  EXPECT_EQ(Http(e->port(), "GET", "/metricsx").status, 404);
  r = Http(e->port(), "POST", "/metrics");
  EXPECT_EQ(r.status, 405);
  EXPECT_THAT(r.headers, HasSubstr("Allow: GET, HEAD"));
  EXPECT_EQ(renders.load(), 3);  // 404 and 405 render nothing

  const int port = e->port();
  e.reset();  // stops: nothing listens any more
  EXPECT_EQ(Http(port, "GET", "/metrics").status, -1);
}

TEST(ServerMetricsEndpointTest, ABusyPortIsUnavailable) {
  auto first = StartEndpoint([] { return std::string(); });
  ASSERT_NE(first, nullptr);
  MetricsEndpointOptions o;
  o.host = "127.0.0.1";
  o.port = first->port();
  auto second = MetricsEndpoint::Start(o, [] { return std::string(); });
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_THAT(std::string(second.status().message()),
              HasSubstr(absl::StrCat("127.0.0.1:", o.port)));
  o.host = "not an address";
  EXPECT_EQ(
      MetricsEndpoint::Start(o, [] { return std::string(); }).status().code(),
      absl::StatusCode::kInvalidArgument);
}

// A client that connects and sends nothing holds the endpoint for at most
// io_timeout.
TEST(ServerMetricsEndpointTest, ASilentClientTimesOut) {
  auto e = StartEndpoint([] { return std::string("ok\n"); },
                         std::chrono::milliseconds(300));
  ASSERT_NE(e, nullptr);
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(e->port()));
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = Http(e->port(), "GET", "/metrics");
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  close(fd);
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "ok\n");
  EXPECT_LT(s, 3.0);
}

std::string Wire(const Positions& p) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  return *EncodeDraco(m, o);
}

TEST(ServerPrometheusTelemetryTest, ServiceCallsModelsAndCodecAreReported) {
  PrometheusTelemetry metrics;
  TestServerOptions o;
  o.telemetry = &metrics;
  auto started = StartTestServer(o);
  ASSERT_TRUE(started.ok()) << started.status();
  const TempRepository& dir = started->dir;
  ModelRepository& repo = *started->repo;
  std::unique_ptr<Server>& server = started->server;
  v1::FaceTune::Stub* stub = started->stub.get();

  std::string text = metrics.Render();
  // Per-method series exist, at 0, for every method before any call.
  for (const char* rpc :
       {"Encode", "Decode", "Transfer", "Neutralize", "Interpolate",
        "GenerateRig", "ListModels", "GetModel"}) {
    EXPECT_EQ(
        PromSample(text, absl::StrCat("facetune_request_duration_seconds_count"
                                      "{rpc=\"",
                                      rpc, "\"}")),
        0)
        << rpc;
    EXPECT_EQ(PromSample(text, absl::StrCat("facetune_mesh_sent_bytes_total"
                                            "{rpc=\"",
                                            rpc, "\"}")),
              0)
        << rpc;
  }
  EXPECT_EQ(PromSample(text, "facetune_models_loaded"), 2);
  EXPECT_EQ(PromSample(text, "facetune_model_info{name=\"ict\",version=\"1\"}"),
            1);
  EXPECT_EQ(PromSample(text, "facetune_model_info{name=\"ict\",version=\"3\"}"),
            1);
  const double load_s = PromSample(
      text, "facetune_model_load_seconds{name=\"ict\",version=\"3\"}");
  EXPECT_GT(load_s, 0);
  EXPECT_LT(load_s, 60);

  // One good Transfer, one with bad Draco bytes.
  const std::string face = Wire(facetune::testing::IctTestModel().faces[1]);
  v1::TransferRequest req;
  req.mutable_model()->set_name("ict");
  req.add_contents()->set_draco(face);
  req.mutable_style()->set_expression("smile");
  v1::TransferResponse ok;
  grpc::ClientContext c1;
  ASSERT_TRUE(stub->Transfer(&c1, req, &ok).ok());
  ASSERT_EQ(ok.meshes_size(), 1);
  req.mutable_contents(0)->set_draco("not draco");
  v1::TransferResponse bad;
  grpc::ClientContext c2;
  EXPECT_EQ(stub->Transfer(&c2, req, &bad).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  v1::ListModelsResponse models;
  grpc::ClientContext c3;
  ASSERT_TRUE(stub->ListModels(&c3, {}, &models).ok());

  text = metrics.Render();
  EXPECT_EQ(
      PromSample(text, "facetune_requests_total{code=\"OK\",rpc=\"Transfer\"}"),
      1);
  EXPECT_EQ(PromSample(text,
                       "facetune_requests_total{code=\"INVALID_ARGUMENT\",rpc="
                       "\"Transfer\"}"),
            1);
  EXPECT_EQ(
      PromSample(text,
                 "facetune_requests_total{code=\"OK\",rpc=\"ListModels\"}"),
      1);
  EXPECT_EQ(
      PromSample(text,
                 "facetune_request_duration_seconds_count{rpc=\"Transfer\"}"),
      2);
  EXPECT_GT(
      PromSample(text,
                 "facetune_request_duration_seconds_sum{rpc=\"Transfer\"}"),
      0);
  EXPECT_EQ(PromSample(text,
                       "facetune_request_duration_seconds_bucket{rpc="
                       "\"Transfer\",le=\"+Inf\"}"),
            2);
  // Exactly the Draco bytes that travelled.
  EXPECT_EQ(
      PromSample(text, "facetune_mesh_received_bytes_total{rpc=\"Transfer\"}"),
      static_cast<double>(face.size() + std::string("not draco").size()));
  EXPECT_EQ(
      PromSample(text, "facetune_mesh_sent_bytes_total{rpc=\"Transfer\"}"),
      static_cast<double>(ok.meshes(0).draco().size()));
  EXPECT_EQ(
      PromSample(text, "facetune_codec_duration_seconds_count{op=\"decode\"}"),
      2);
  EXPECT_EQ(
      PromSample(text, "facetune_codec_duration_seconds_count{op=\"encode\"}"),
      1);
  // The model ran once (the bad request failed before it), for part of the
  // call's time.
  EXPECT_EQ(
      PromSample(text,
                 "facetune_model_duration_seconds_count{rpc=\"Transfer\"}"),
      1);
  EXPECT_GT(
      PromSample(text, "facetune_model_duration_seconds_sum{rpc=\"Transfer\"}"),
      0);
  EXPECT_LT(
      PromSample(text, "facetune_model_duration_seconds_sum{rpc=\"Transfer\"}"),
      PromSample(text,
                 "facetune_request_duration_seconds_sum{rpc=\"Transfer\"}"));
  EXPECT_EQ(PromSample(text, "facetune_inflight_requests"), 0);

  // A reload that removes version 1 drops its series.
  std::filesystem::remove_all(std::filesystem::path(dir.root()) / "ict" / "1");
  ASSERT_TRUE(repo.Reload().ok());
  text = metrics.Render();
  EXPECT_EQ(PromSample(text, "facetune_models_loaded"), 1);
  EXPECT_TRUE(std::isnan(
      PromSample(text, "facetune_model_info{name=\"ict\",version=\"1\"}")));
  EXPECT_EQ(PromSample(text, "facetune_model_info{name=\"ict\",version=\"3\"}"),
            1);

  // A bundle that fails to load counts once while its file stays the same,
  // and ListModels says why the version is missing.
  started->dir.AddFile("ict/5/model.ftb", "not a bundle");
  ASSERT_TRUE(repo.Reload().ok());
  ASSERT_TRUE(repo.Reload().ok());
  text = metrics.Render();
  EXPECT_EQ(PromSample(text,
                       "facetune_model_load_failures_total{name=\"ict\","
                       "version=\"5\"}"),
            1);
  grpc::ClientContext ctx;
  v1::ListModelsResponse list;
  ASSERT_TRUE(stub->ListModels(&ctx, {}, &list).ok());
  ASSERT_EQ(list.failures_size(), 1);
  EXPECT_EQ(list.failures(0).model().name(), "ict");
  EXPECT_EQ(list.failures(0).model().version(), 5);
  EXPECT_FALSE(list.failures(0).error().empty());
  EXPECT_FALSE(list.failures(0).serving_previous());
  EXPECT_EQ(list.models_size(), 1);
  server.reset();
}

// Rejected calls count too, with their code, and never hold a slot.
TEST(ServerPrometheusTelemetryTest, RejectedCallsAreCounted) {
  PrometheusTelemetry metrics;
  TestServerOptions o;
  o.versions.clear();
  o.server.service.max_inflight = 0;
  o.telemetry = &metrics;
  auto started = StartTestServer(o);
  ASSERT_TRUE(started.ok()) << started.status();
  v1::FaceTune::Stub* stub = started->stub.get();
  for (int i = 0; i < 3; ++i) {
    v1::ListModelsResponse r;
    grpc::ClientContext ctx;
    EXPECT_EQ(stub->ListModels(&ctx, {}, &r).error_code(),
              grpc::StatusCode::RESOURCE_EXHAUSTED);
  }
  const std::string text = metrics.Render();
  EXPECT_EQ(PromSample(text,
                       "facetune_requests_total{code=\"RESOURCE_EXHAUSTED\","
                       "rpc=\"ListModels\"}"),
            3);
  EXPECT_EQ(PromSample(text, "facetune_inflight_requests"), 0);
  EXPECT_EQ(PromSample(text, "facetune_models_loaded"), 0);
}

}  // namespace
}  // namespace facetune::server
