// A server binary run as a child process, for tests and benchmarks that talk
// to the real facetune-server over loopback (no GoogleTest in it).
#ifndef FACETUNE_TESTS_TESTING_SERVER_PROCESS_H_
#define FACETUNE_TESTS_TESTING_SERVER_PROCESS_H_

#include <sys/types.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace facetune::testing {

struct ServerProcessOptions {
  std::string binary;
  std::vector<std::string> args;  // argv after argv[0]
  // Set in the child's environment on top of this process's (replacing a
  // variable of the same name).
  std::vector<std::pair<std::string, std::string>> env;
  // File that receives the child's stdout and stderr (truncated first);
  // empty: the child writes to this process's stdout and stderr.
  std::string log_path;
};

// A child process started with posix_spawn. Stop() (also run by the
// destructor) sends SIGTERM, then SIGKILL after a grace period.
class ServerProcess {
 public:
  // InvalidArgument when the binary cannot be started.
  static absl::StatusOr<std::unique_ptr<ServerProcess>> Start(
      const ServerProcessOptions& options);

  ~ServerProcess() { Stop(); }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  pid_t pid() const { return pid_; }
  const std::vector<std::string>& args() const { return args_; }
  const std::string& log_path() const { return log_path_; }

  // False once the process has exited (reaped).
  bool Alive();

  // FailedPrecondition naming the log and quoting its last 2,000 bytes;
  // for a process found dead while it was expected to serve.
  absl::Status ExitedError() const;

  // Waits until 127.0.0.1:`port` accepts TCP connections (gRPC's first
  // connection attempts, made while nothing listened, would each wait for
  // their timeout). ExitedError() when the process exits first,
  // DeadlineExceeded after `timeout_s`.
  absl::Status WaitListening(int port, double timeout_s);

  // Waits for the process to exit. Its exit code, or -signal if a signal
  // ended it.
  int Wait();

  // SIGTERM, wait up to `grace_s`, then SIGKILL. The exit code, or -signal
  // if a signal ended it (-9 when it had to be killed).
  int Stop(double grace_s = 20);

 private:
  ServerProcess(pid_t pid, std::vector<std::string> args, std::string log_path)
      : pid_(pid), args_(std::move(args)), log_path_(std::move(log_path)) {}

  int ExitCode() const;

  const pid_t pid_;
  const std::vector<std::string> args_;
  const std::string log_path_;
  bool exited_ = false;
  int exit_status_ = 0;  // waitpid's status once exited_
};

}  // namespace facetune::testing

#endif  // FACETUNE_TESTS_TESTING_SERVER_PROCESS_H_
