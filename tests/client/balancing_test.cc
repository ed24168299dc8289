// Channels (client/channel.h): the load-balancing policy a target gets, TLS
// file checks, round_robin vs pick_first over two servers, a dns:/// target,
// and mTLS with a bearer token against the real server library.
#include <algorithm>
#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/channel.h"
#include "client/commands.h"
#include "client/rpc_client.h"
#include "core/mesh/draco_codec.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/server.h"
#include "tests/client/client_test_fixture.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/test_data.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using ::facetune::client::testing::Backend;
using ::facetune::client::testing::ClientTest;
using ::facetune::client::testing::Proxy;
using ::facetune::client::testing::ReadBack;
using ::testing::HasSubstr;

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
  // Retarget streams are calls too: round_robin spreads them the same way
  // (the service keeps no state between calls).
  v1::Mesh face;
  {
    Mesh m;
    m.positions = ::facetune::testing::IctNeutral().positions;
    DracoEncodeOptions e;
    e.method = DracoMethod::kPositionsOnly;
    face.set_draco(*EncodeDraco(m, e));
  }
  for (int i = 0; i < 10; ++i) {
    grpc::ClientContext context;
    auto s = client.OpenRetarget(&context);
    v1::RetargetRequest open;
    open.mutable_session()->mutable_model()->set_name("ict");
    *open.mutable_session()->mutable_avatar() = face;
    v1::RetargetResponse r;
    ASSERT_TRUE(s->Write(open) && s->Read(&r) && r.has_opened());
    s->WritesDone();
    ASSERT_TRUE(s->Finish().ok());
  }
  EXPECT_GE(a.service.calls(), 5 + 3);
  EXPECT_GE(b.service.calls(), 5 + 3);
  EXPECT_EQ(a.service.calls() + b.service.calls(), 30);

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

}  // namespace
}  // namespace facetune::client
