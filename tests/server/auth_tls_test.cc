// Bearer-token auth and TLS / mutual TLS on the main port, over real gRPC on
// loopback, with certificates made by the openssl CLI at test time; the
// plaintext health port carries health only.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/auth.h"
#include "server/model_repository.h"
#include "server/prometheus_telemetry.h"
#include "server/server.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::HealthStatus;
using ::facetune::server::testing::PromSample;
using ::facetune::server::testing::ReadFileOrDie;
using ::facetune::server::testing::StartTestServer;
using ::facetune::server::testing::TempRepository;
using ::facetune::server::testing::TestPki;
using ::facetune::server::testing::TestServer;
using ::facetune::server::testing::TestServerOptions;
using ::testing::HasSubstr;

// ListModels with an optional authorization value; the status.
grpc::Status ListModels(const std::shared_ptr<grpc::Channel>& channel,
                        const std::string& authorization = "") {
  auto stub = v1::FaceTune::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (!authorization.empty()) ctx.AddMetadata("authorization", authorization);
  v1::ListModelsResponse r;
  return stub->ListModels(&ctx, {}, &r);
}

// A repository with one model, a server over it and its metrics.
struct Fixture {
  explicit Fixture(ServerOptions so) {
    TestServerOptions o;
    o.versions = {1};
    o.server = std::move(so);
    o.server.address = "127.0.0.1:0";
    o.server.health_address = "127.0.0.1:0";
    o.telemetry = &metrics;
    auto s = StartTestServer(o);
    EXPECT_TRUE(s.ok()) << s.status();
    if (s.ok()) {
      test_server.emplace(*std::move(s));
      server = test_server->server.get();
    }
  }
  std::string main_target() const {
    return absl::StrCat("127.0.0.1:", server->port());
  }
  std::shared_ptr<grpc::Channel> Plaintext() const {
    return grpc::CreateChannel(main_target(),
                               grpc::InsecureChannelCredentials());
  }
  std::shared_ptr<grpc::Channel> Health() const {
    return grpc::CreateChannel(
        absl::StrCat("127.0.0.1:", server->health_port()),
        grpc::InsecureChannelCredentials());
  }

  PrometheusTelemetry metrics;
  // After `metrics`: the server stops before the telemetry it reports to.
  std::optional<TestServer> test_server;
  Server* server = nullptr;  // test_server's; null when it did not start
};

// --- bearer tokens -----------------------------------------------------------

TEST(ServerAuthTest, ConstantTimeEquals) {
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "ab"));
  EXPECT_FALSE(ConstantTimeEquals("ab", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("", "a"));
  EXPECT_FALSE(ConstantTimeEquals(std::string("a\0", 2), "a"));
}

// Median nanoseconds of kBatch calls of `eq`, over token vs. a copy that
// differs in its first byte and over token vs. one that differs in its last,
// sampled alternately (drift and preemption hit both alike); last / first.
using EqualsFn = bool (*)(absl::string_view, absl::string_view);
double LastOverFirstMismatchTime(EqualsFn eq) {
  constexpr size_t kBytes = 64 << 10;
  constexpr int kBatch = 16, kSamples = 201;
  std::string token(kBytes, 'a');
  for (size_t i = 0; i < kBytes; ++i) token[i] = 'a' + (i * 7) % 26;
  std::string first = token, last = token;
  first.front() ^= 1;
  last.back() ^= 1;
  volatile bool sink = false;
  auto batch_ns = [&](const std::string& other) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < kBatch; ++i) sink = sink ^ eq(token, other);
    return std::chrono::duration<double, std::nano>(
               std::chrono::steady_clock::now() - start)
        .count();
  };
  std::vector<double> f, l;
  for (int i = 0; i < kSamples; ++i) {
    f.push_back(batch_ns(first));
    l.push_back(batch_ns(last));
  }
  std::nth_element(f.begin(), f.begin() + kSamples / 2, f.end());
  std::nth_element(l.begin(), l.begin() + kSamples / 2, l.end());
  return l[kSamples / 2] / std::max(f[kSamples / 2], 1.0);
}

// What the check must tell apart: comparisons that stop at the first
// difference.
__attribute__((noinline)) bool EarlyExitEquals(absl::string_view a,
                                               absl::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) return false;
  }
  return true;
}
__attribute__((noinline)) bool MemcmpEquals(absl::string_view a,
                                            absl::string_view b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size()) == 0;
}

// The time of ConstantTimeEquals does not depend on where the tokens differ;
// the same measurement sees an early-exit loop (ratio ~5,000 in a release
// build) and memcmp (~150; ~2 under ASan, whose memcmp interceptor reads both
// ranges whole first, so that half is off there).
TEST(ServerAuthTest, ConstantTimeEqualsTakesAsLongWhereverTheTokensDiffer) {
  const double ct = LastOverFirstMismatchTime(ConstantTimeEquals);
  const double early = LastOverFirstMismatchTime(EarlyExitEquals);
  const double memcmp = LastOverFirstMismatchTime(MemcmpEquals);
  std::printf(
      "last/first-byte mismatch time: ConstantTimeEquals %.2f, "
      "early exit %.0f, memcmp %.1f\n",
      ct, early, memcmp);
  EXPECT_GT(ct, 0.5);
  EXPECT_LT(ct, 2.0);
  EXPECT_GT(early, 10.0);
#ifndef __SANITIZE_ADDRESS__
  EXPECT_GT(memcmp, 4.0);
#endif
}

TEST(ServerAuthTest, CheckBearerToken) {
  EXPECT_TRUE(CheckBearerToken("Bearer t0k", "t0k").ok());
  EXPECT_TRUE(CheckBearerToken("bearer t0k", "t0k").ok());
  EXPECT_TRUE(CheckBearerToken("BEARER  t0k ", "t0k").ok());
  for (const char* bad : {"", "t0k", "Bearer", "Bearer ", "Bearer t0",
                          "Bearer t0kk", "Basic t0k", "Bearert0k"}) {
    const absl::Status s = CheckBearerToken(bad, "t0k");
    EXPECT_EQ(s.code(), absl::StatusCode::kUnauthenticated) << bad;
    EXPECT_THAT(std::string(s.message()), ::testing::Not(HasSubstr("t0k")))
        << bad;
  }
}

TEST(ServerAuthTest, LoadBearerToken) {
  TempRepository dir;
  const std::string file = dir.AddFile("token", "  s3cret-token\n");
  auto t = LoadBearerToken(file, nullptr);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(*t, "s3cret-token");
  t = LoadBearerToken("", "from-env\n");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(*t, "from-env");
  t = LoadBearerToken("", nullptr);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(*t, "");  // no auth
  t = LoadBearerToken("", "");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(*t, "");
  EXPECT_EQ(LoadBearerToken(file, "x").status().code(),
            absl::StatusCode::kInvalidArgument);  // both
  EXPECT_EQ(LoadBearerToken(dir.root() + "/missing", nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      LoadBearerToken(dir.AddFile("empty", "\n"), nullptr).status().code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      LoadBearerToken(dir.AddFile("two", "a b\n"), nullptr).status().code(),
      absl::StatusCode::kInvalidArgument);
}

TEST(ServerAuthTest, FaceTuneCallsNeedTheTokenHealthAndReflectionDoNot) {
  ServerOptions so;
  so.service.bearer_token = "s3cret-token";
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  const auto ch = f.Plaintext();

  grpc::Status s = ListModels(ch);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(s.error_message(), HasSubstr("authorization: Bearer"));
  s = ListModels(ch, "Bearer wrong-token");
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(s.error_message(), HasSubstr("invalid bearer token"));
  EXPECT_EQ(ListModels(ch, "Basic czNjcmV0LXRva2Vu").error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(ListModels(ch, "Bearer s3cret-token").ok());
  EXPECT_TRUE(ListModels(ch, "bearer s3cret-token").ok());

  // Every RPC is behind it, not only ListModels.
  {
    auto stub = v1::FaceTune::NewStub(ch);
    grpc::ClientContext ctx;
    v1::TransferRequest req;
    req.mutable_model()->set_name("ict");
    v1::TransferResponse r;
    EXPECT_EQ(stub->Transfer(&ctx, req, &r).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
  }

  // Health (both ports) and reflection stay open.
  EXPECT_EQ(HealthStatus(ch, kFaceTuneServiceName), 1);
  EXPECT_EQ(HealthStatus(f.Health(), kFaceTuneServiceName), 1);
  grpc::GenericStub generic(ch);
  const std::string req("\x3a\x00", 2);
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::ClientContext ctx;
  std::promise<grpc::Status> done;
  generic.UnaryCall(
      &ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
      grpc::StubOptions(), &in, &out,
      [&](grpc::Status st) { done.set_value(st); });
  EXPECT_TRUE(done.get_future().get().ok());

  const std::string text = f.metrics.Render();
  EXPECT_EQ(PromSample(text,
                       "facetune_requests_total{code=\"UNAUTHENTICATED\","
                       "rpc=\"ListModels\"}"),
            3);
  EXPECT_EQ(
      PromSample(text,
                 "facetune_requests_total{code=\"OK\",rpc=\"ListModels\"}"),
      2);
}

TEST(ServerAuthTest, NoTokenConfiguredMeansNoAuth) {
  Fixture f(ServerOptions{});
  ASSERT_NE(f.server, nullptr);
  EXPECT_TRUE(ListModels(f.Plaintext()).ok());
  EXPECT_TRUE(ListModels(f.Plaintext(), "Bearer anything").ok());
}

// --- TLS -------------------------------------------------------------------

// Without openssl on PATH the test PKI is not made, and the TLS tests, which
// assert it in SetUp, fail rather than skip (the whole binary is run that
// way by server.tls_tests_fail_without_openssl).
TEST(ServerTlsPkiTest, MakeTestPkiFailsWithoutOpenssl) {
  TempRepository dir;
  const std::string empty = dir.root() + "/empty-path";
  std::filesystem::create_directories(empty);
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path != nullptr ? old_path : "";
  ASSERT_EQ(setenv("PATH", empty.c_str(), 1), 0);
  TestPki pki;
  const bool made = testing::MakeTestPki(dir.root(), &pki);
  if (old_path != nullptr) {
    setenv("PATH", saved.c_str(), 1);
  } else {
    unsetenv("PATH");
  }
  EXPECT_FALSE(made);
  EXPECT_FALSE(std::filesystem::exists(pki.ca_cert));
}

class ServerTlsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempRepository();
    pki_ = new TestPki();
    pki_ok_ = testing::MakeTestPki(dir_->root(), pki_);
  }
  static void TearDownTestSuite() {
    delete pki_;
    delete dir_;
  }
  void SetUp() override {
    ASSERT_TRUE(pki_ok_) << "openssl could not make the test certificates "
                            "(see stderr); TLS tests fail without it";
  }

  static TlsOptions ServerTls() {
    TlsOptions t;
    t.cert_chain_pem = ReadFileOrDie(pki_->server_cert);
    t.private_key_pem = ReadFileOrDie(pki_->server_key);
    return t;
  }
  // A TLS channel trusting the test CA, optionally presenting a client
  // certificate.
  static std::shared_ptr<grpc::Channel> TlsChannel(
      const std::string& target, const std::string& cert = "",
      const std::string& key = "") {
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = ReadFileOrDie(pki_->ca_cert);
    if (!cert.empty()) {
      o.pem_cert_chain = ReadFileOrDie(cert);
      o.pem_private_key = ReadFileOrDie(key);
    }
    grpc::ChannelArguments args;
    args.SetSslTargetNameOverride("localhost");
    return grpc::CreateCustomChannel(target, grpc::SslCredentials(o), args);
  }

  static TempRepository* dir_;
  static TestPki* pki_;
  static bool pki_ok_;
};
bool ServerTlsTest::pki_ok_ = false;
TempRepository* ServerTlsTest::dir_ = nullptr;
TestPki* ServerTlsTest::pki_ = nullptr;

TEST_F(ServerTlsTest, TlsClientsSucceedPlaintextClientsFail) {
  ServerOptions so;
  so.tls = ServerTls();
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  EXPECT_TRUE(ListModels(TlsChannel(f.main_target())).ok());
  // A client certificate is not asked for, so one that is sent is ignored.
  EXPECT_TRUE(ListModels(TlsChannel(f.main_target(), pki_->other_client_cert,
                                    pki_->other_client_key))
                  .ok());
  const grpc::Status plain = ListModels(f.Plaintext());
  EXPECT_EQ(plain.error_code(), grpc::StatusCode::UNAVAILABLE)
      << plain.error_message();
  EXPECT_LT(HealthStatus(f.Plaintext(), ""), 0);
}

TEST_F(ServerTlsTest, HealthPortIsPlaintextAndCarriesHealthOnly) {
  ServerOptions so;
  so.tls = ServerTls();
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  EXPECT_EQ(HealthStatus(f.Health(), ""), 1);
  EXPECT_EQ(HealthStatus(f.Health(), kFaceTuneServiceName), 1);
  EXPECT_EQ(HealthStatus(TlsChannel(f.main_target()), kFaceTuneServiceName), 1);
  // FaceTune is not served there: TLS cannot be bypassed.
  EXPECT_EQ(ListModels(f.Health()).error_code(),
            grpc::StatusCode::UNIMPLEMENTED);
  // Drain shows on the health port too.
  f.server->Shutdown(std::chrono::system_clock::now() +
                     std::chrono::seconds(1));
  EXPECT_LT(HealthStatus(f.Health(), ""), 0);
}

TEST_F(ServerTlsTest, MutualTlsRejectsClientsWithoutAValidCertificate) {
  ServerOptions so;
  so.tls = ServerTls();
  so.tls.client_ca_pem = ReadFileOrDie(pki_->ca_cert);
  so.tls.require_client_cert = true;
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  EXPECT_TRUE(ListModels(TlsChannel(f.main_target(), pki_->client_cert,
                                    pki_->client_key))
                  .ok());
  const grpc::Status none = ListModels(TlsChannel(f.main_target()));
  EXPECT_EQ(none.error_code(), grpc::StatusCode::UNAVAILABLE)
      << none.error_message();
  EXPECT_EQ(ListModels(TlsChannel(f.main_target(), pki_->other_client_cert,
                                  pki_->other_client_key))
                .error_code(),
            grpc::StatusCode::UNAVAILABLE);
  EXPECT_NE(ListModels(f.Plaintext()).error_code(), grpc::StatusCode::OK);
  // Probes still need no certificate.
  EXPECT_EQ(HealthStatus(f.Health(), kFaceTuneServiceName), 1);
}

TEST_F(ServerTlsTest, OptionalClientCertificatesAreVerifiedWhenSent) {
  ServerOptions so;
  so.tls = ServerTls();
  so.tls.client_ca_pem = ReadFileOrDie(pki_->ca_cert);
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  EXPECT_TRUE(ListModels(TlsChannel(f.main_target())).ok());
  EXPECT_TRUE(ListModels(TlsChannel(f.main_target(), pki_->client_cert,
                                    pki_->client_key))
                  .ok());
  EXPECT_EQ(ListModels(TlsChannel(f.main_target(), pki_->other_client_cert,
                                  pki_->other_client_key))
                .error_code(),
            grpc::StatusCode::UNAVAILABLE);
}

TEST_F(ServerTlsTest, TlsAndTokenTogether) {
  ServerOptions so;
  so.tls = ServerTls();
  so.service.bearer_token = "s3cret-token";
  Fixture f(so);
  ASSERT_NE(f.server, nullptr);
  EXPECT_EQ(ListModels(TlsChannel(f.main_target())).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(
      ListModels(TlsChannel(f.main_target()), "Bearer s3cret-token").ok());
}

TEST_F(ServerTlsTest, InconsistentOptionsAreRejected) {
  auto start = [&](const TlsOptions& t) {
    TestServerOptions o;
    o.versions.clear();
    o.server.tls = t;
    return StartTestServer(o).status();
  };
  TlsOptions t = ServerTls();
  t.private_key_pem.clear();
  EXPECT_EQ(start(t).code(), absl::StatusCode::kInvalidArgument);
  t = ServerTls();
  t.require_client_cert = true;  // without a CA
  absl::Status s = start(t);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("client CA"));
  t = TlsOptions();
  t.client_ca_pem = ReadFileOrDie(pki_->ca_cert);  // without TLS
  EXPECT_EQ(start(t).code(), absl::StatusCode::kInvalidArgument);
  t = ServerTls();
  t.private_key_pem =
      "-----BEGIN PRIVATE KEY-----\nnot a key\n"
      "-----END PRIVATE KEY-----\n";
  s = start(t);
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable) << s;
}

}  // namespace
}  // namespace facetune::server
