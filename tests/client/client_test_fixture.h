// Shared by the tests of the facetune CLI's client functions
// (client/commands.h, client/batch.h, client/channel.h): the real
// facetune-server library on loopback (port 0) with a real bundle
// (tests/core/model's IctTestModel), proxy services in front of it that fail
// on purpose (UNAVAILABLE, ...) or count calls and record metadata, and the
// ClientTest fixture (one backend per test binary, a temporary directory
// per test).
#ifndef FACETUNE_TESTS_CLIENT_CLIENT_TEST_FIXTURE_H_
#define FACETUNE_TESTS_CLIENT_CLIENT_TEST_FIXTURE_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "client/rpc_client.h"
#include "core/mesh/mesh.h"
#include "core/model/face_model.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "server/model_repository.h"
#include "server/server.h"
#include "tests/server/server_test_util.h"

namespace facetune::client::testing {

// 15-bit output quantization over a ~200 mm face: ~0.005 mm.
inline constexpr double kWireMm = 0.02;
// Raw float32 both ways: only libtorch's thread-count-dependent rounding.
inline constexpr double kRawMm = 1e-3;

// The test model's faces (tests/core/model/test_model.h).
const std::vector<Positions>& Faces();

// Largest coordinate difference; infinity when the vertex counts differ.
double MaxDiff(const Positions& a, const Positions& b);

// The mesh at `path` (degenerate faces allowed); an empty mesh and a test
// failure when it cannot be read.
Mesh ReadBack(const std::string& path);

// A loopback TCP port free when asked (bound and released).
using ::facetune::server::testing::FreePort;

// A real repository (ict versions 1 and 3) and server (2 workers) on
// `address`, with `tls` and `token`.
struct Backend : ::facetune::server::testing::TestServer {
  explicit Backend(const std::string& address = "127.0.0.1:0",
                   const ::facetune::server::TlsOptions& tls = {},
                   const std::string& token = "");
  std::shared_ptr<const FaceModel> Model(int64_t version = 3) const;
};

// An insecure channel that reconnects within 100-200 ms.
std::shared_ptr<grpc::Channel> Connect(const std::string& target);

// A FaceTune service that forwards to a backend, after failing the first
// `failures` calls (any method) with `code`, and records each call's
// authorization metadata.
class ProxyService final : public v1::FaceTune::Service {
 public:
  ProxyService(const std::string& backend, int failures, grpc::StatusCode code);

  int calls() const { return calls_.load(); }
  // Each call waits this long before it is answered.
  void set_delay_ms(int ms) { delay_ms_ = ms; }
  std::vector<std::string> authorizations() const;

#define FACETUNE_PROXY(Method)                                   \
  grpc::Status Method(grpc::ServerContext* context,              \
                      const v1::Method##Request* request,        \
                      v1::Method##Response* response) override { \
    if (grpc::Status s = Before(context); !s.ok()) return s;     \
    grpc::ClientContext forward;                                 \
    return backend_->Method(&forward, *request, response);       \
  }
  FACETUNE_PROXY(Encode)
  FACETUNE_PROXY(Decode)
  FACETUNE_PROXY(Transfer)
  FACETUNE_PROXY(Neutralize)
  FACETUNE_PROXY(Interpolate)
  FACETUNE_PROXY(GenerateRig)
  FACETUNE_PROXY(ListModels)
  FACETUNE_PROXY(GetModel)
#undef FACETUNE_PROXY
  // Forwards a Retarget stream message by message (one frame in flight).
  grpc::Status Retarget(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<v1::RetargetResponse, v1::RetargetRequest>*
          stream) override;

 private:
  grpc::Status Before(grpc::ServerContext* context);

  std::unique_ptr<v1::FaceTune::Stub> backend_;
  std::atomic<int> failures_;
  const grpc::StatusCode code_;
  std::atomic<int> calls_{0};
  std::atomic<int> delay_ms_{0};
  mutable absl::Mutex mu_;
  std::vector<std::string> authorizations_ ABSL_GUARDED_BY(mu_);
};

// A ProxyService on its own loopback port.
struct Proxy {
  Proxy(const std::string& backend, int failures,
        grpc::StatusCode code = grpc::StatusCode::UNAVAILABLE);
  ~Proxy();
  ProxyService service;
  int port = 0;
  std::unique_ptr<grpc::Server> server;
  std::string target;
};

// One Backend (and a channel and stub to it) for the whole test suite; a
// fresh temporary directory for each test.
class ClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite();
  static void TearDownTestSuite();
  void SetUp() override;
  void TearDown() override;

  static const FaceModel& model() { return *backend_->Model(); }
  static const Mesh& tmpl() { return model().template_mesh(); }

  // Face i of the test model with the template's triangles, written to
  // tmp_/name.
  std::string WriteFace(int i, const std::string& name) const;
  std::string Path(const std::string& name) const {
    return (tmp_ / name).string();
  }
  // Raw float32 inputs, 120 s deadline.
  static ClientOptions Raw();
  static FaceTuneClient MakeClient(ClientOptions o = Raw()) {
    return FaceTuneClient(stub_, o);
  }

  static Backend* backend_;
  static std::shared_ptr<grpc::Channel>* channel_;
  static v1::FaceTune::Stub* stub_;
  std::filesystem::path tmp_;
};

}  // namespace facetune::client::testing

#endif  // FACETUNE_TESTS_CLIENT_CLIENT_TEST_FIXTURE_H_
