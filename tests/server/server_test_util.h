// Test helpers for tests/server and tests/client: a temporary model
// repository filled with tests/core/model's IctTestModel bundle (real ICT
// template, untrained generator; about 0.5 s to build once per process), the
// real server library started on it in-process on loopback, a free loopback
// port, an HTTP/1.0 GET over loopback, a Prometheus text-format lookup, and a
// throwaway PKI made with the openssl CLI.
#ifndef FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
#define FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "server/model_repository.h"
#include "server/server.h"
#include "server/telemetry.h"

namespace facetune::server::testing {

class TempRepository {
 public:
  TempRepository();   // a fresh directory under $TMPDIR (or /tmp)
  ~TempRepository();  // removes it
  TempRepository(const TempRepository&) = delete;
  TempRepository& operator=(const TempRepository&) = delete;
  // The directory moves with the object; the source owns none afterwards.
  TempRepository(TempRepository&& other) noexcept;
  TempRepository& operator=(TempRepository&&) = delete;

  const std::string& root() const { return root_; }
  // Writes the test bundle as <root>/<name>/<version>/model.ftb; returns the
  // file's path. Aborts on failure.
  std::string AddModel(const std::string& name, int64_t version);
  // Writes `bytes` to <root>/<relative_path>, creating directories.
  std::string AddFile(const std::string& relative_path,
                      const std::string& bytes);

 private:
  std::string root_;
};

// ServerOptions with the main port on 127.0.0.1:0 (a free one) and no
// health port; the rest at their defaults.
ServerOptions LoopbackServerOptions();

struct TestServerOptions {
  // Versions of the test bundle written as model "ict" before the
  // repository loads; empty: an empty repository.
  std::vector<int64_t> versions = {1, 3};
  ServerOptions server = LoopbackServerOptions();
  Telemetry* telemetry = nullptr;  // null: none; must outlive the server
};

// A model repository in a temporary directory and the real server on it,
// with an insecure channel and a stub to its main port. Members are
// destroyed in reverse order: the server stops before the repository goes.
struct TestServer {
  TempRepository dir;
  std::unique_ptr<ModelRepository> repo;
  std::unique_ptr<Server> server;
  std::string target;  // 127.0.0.1:<main port>
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::FaceTune::Stub> stub;
};

// The repository's or Server::Start's error when either fails.
absl::StatusOr<TestServer> StartTestServer(const TestServerOptions& o = {});
// The same; aborts with the error on stderr when it fails.
TestServer StartTestServerOrDie(const TestServerOptions& o = {});

// A port of 127.0.0.1 that was free a moment ago
// (facetune::testing::FreeLoopbackPort); aborts when none can be had.
int FreePort();

// One HTTP/1.0 request to 127.0.0.1:`port`; status -1 when nothing came
// back (refused, closed, 10 s timeout).
struct HttpResponse {
  int status = -1;
  std::string headers;  // the status line and headers
  std::string body;
};
HttpResponse Http(int port, const std::string& method, const std::string& path);

// The value of the sample `series` (name and labels exactly as rendered,
// e.g. `facetune_requests_total{code="OK",rpc="Transfer"}`) in a Prometheus
// text page; NaN when absent.
double PromSample(const std::string& text, const std::string& series);

// A CA, a server certificate for localhost / 127.0.0.1 and a client
// certificate signed by it, and a client certificate from another CA, as
// PEM files in `dir` (EC P-256, one day), made with `openssl`.
struct TestPki {
  std::string ca_cert, server_cert, server_key, client_cert, client_key,
      other_client_cert, other_client_key;  // file paths
};
// False (and a message on stderr) when openssl is not on PATH or fails; the
// tests that need it then fail (server.tls_tests_fail_without_openssl).
bool MakeTestPki(const std::string& dir, TestPki* pki);

// The whole file; aborts when it cannot be read.
std::string ReadFileOrDie(const std::string& path);

// The grpc.health.v1 status of `service` on `channel`, by hand-encoded
// messages: 1 SERVING, 2 NOT_SERVING, 0 UNKNOWN or an unreadable answer;
// -code for a failed call.
int HealthStatus(const std::shared_ptr<grpc::Channel>& channel,
                 const std::string& service,
                 std::chrono::milliseconds deadline = std::chrono::seconds(10));

}  // namespace facetune::server::testing

#endif  // FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
