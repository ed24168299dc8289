// Test helpers for tests/server: a temporary model repository filled with
// tests/core/model's IctTestModel bundle (real ICT template, untrained
// generator; about 0.5 s to build once per process), an HTTP/1.0 GET over
// loopback, a Prometheus text-format lookup, and a throwaway PKI made with
// the openssl CLI.
#ifndef FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
#define FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_

#include <cstdint>
#include <string>

namespace facetune::server::testing {

class TempRepository {
 public:
  TempRepository();   // a fresh directory under $TMPDIR (or /tmp)
  ~TempRepository();  // removes it
  TempRepository(const TempRepository&) = delete;
  TempRepository& operator=(const TempRepository&) = delete;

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
// False (and a message on stderr) when openssl fails.
bool MakeTestPki(const std::string& dir, TestPki* pki);

// The whole file; aborts when it cannot be read.
std::string ReadFileOrDie(const std::string& path);

}  // namespace facetune::server::testing

#endif  // FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
