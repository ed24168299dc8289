// Helpers of the tests that run the real facetune-server binary under load
// (drain, reload, limits, idle connections): the binary started on a free
// loopback port over a repository and waited for until it is ready, callers
// that each hold their own channel (and so their own TCP connection) and
// call in a loop with long deadlines, and a tally of the status codes they
// got. No GoogleTest in it.
#ifndef FACETUNE_TESTS_SERVER_LOAD_TEST_UTIL_H_
#define FACETUNE_TESTS_SERVER_LOAD_TEST_UTIL_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/statusor.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "tests/testing/server_process.h"

namespace facetune::server::testing {

// A Transfer of the test bundle's template (positions-only Draco) to
// "smile" with model "ict" at `version` (0: the newest loaded).
v1::TransferRequest SmileTransferRequest(int64_t version = 0);

// The status codes of a run's calls, with the message of the first call of
// each code. Thread-safe.
class CallCodes {
 public:
  void Add(const grpc::Status& s);
  int Count(grpc::StatusCode code) const;
  int Total() const;
  // One line per code: "  code N: K call(s), e.g. "message"".
  std::string Describe() const;

 private:
  mutable std::mutex mu_;
  std::map<grpc::StatusCode, int> counts_;
  std::map<grpc::StatusCode, std::string> first_message_;
};

// A channel to `target` with its own TCP connection (a local subchannel
// pool) and messages up to the service's limit each way.
std::shared_ptr<grpc::Channel> OwnConnection(const std::string& target);

// The real server binary, started with `args` (the port, host and
// repository flags are added, and --health-port 0 --metrics-port 0 unless
// `args` names them) and ready: its port listens and
// "facetune.v1.FaceTune" is SERVING.
struct RunningServer {
  std::unique_ptr<facetune::testing::ServerProcess> process;
  int port = 0;
  std::string target;  // 127.0.0.1:<port>
  std::shared_ptr<grpc::Channel> probe;
};
// The start's error, or DeadlineExceeded when the server is not ready within
// `limit`.
absl::StatusOr<RunningServer> StartServerBinary(
    const std::string& binary, const std::string& repository,
    const std::vector<std::string>& args, const std::string& log_path,
    std::chrono::seconds limit = std::chrono::seconds(30));

// `count` callers, each on its own connection, running `call` (with the
// caller's index, 0 .. count - 1) again and again until Stop() (or until a
// call returns a status `keep_going` rejects; default: any non-OK status ends
// that caller). Every status is added to codes().
class Callers {
 public:
  using Call =
      std::function<grpc::Status(int caller, v1::FaceTune::Stub& stub)>;
  Callers(const std::string& target, int count, Call call,
          std::function<bool(const grpc::Status&)> keep_going = nullptr);
  ~Callers();  // Stop()
  Callers(const Callers&) = delete;
  Callers& operator=(const Callers&) = delete;

  void Stop();  // joins every caller; idempotent
  const CallCodes& codes() const { return codes_; }

 private:
  std::atomic<bool> stop_{false};
  CallCodes codes_;
  std::vector<std::thread> threads_;
};

}  // namespace facetune::server::testing

#endif  // FACETUNE_TESTS_SERVER_LOAD_TEST_UTIL_H_
