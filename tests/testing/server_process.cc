#include "tests/testing/server_process.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"

namespace facetune::testing {
namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point After(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(seconds));
}

// The last `bytes` of a file.
std::string Tail(const std::string& path, size_t bytes) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  const std::string all = s.str();
  return all.size() <= bytes ? all : all.substr(all.size() - bytes);
}

// This process's environment with `overrides` set ("NAME=value" strings).
std::vector<std::string> ChildEnvironment(
    const std::vector<std::pair<std::string, std::string>>& overrides) {
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    bool replaced = false;
    for (const auto& [name, value] : overrides) {
      replaced = replaced || entry.rfind(name + "=", 0) == 0;
    }
    if (!replaced) env.push_back(entry);
  }
  for (const auto& [name, value] : overrides) {
    env.push_back(absl::StrCat(name, "=", value));
  }
  return env;
}

std::vector<char*> Pointers(std::vector<std::string>& strings) {
  std::vector<char*> out;
  for (std::string& s : strings) out.push_back(s.data());
  out.push_back(nullptr);
  return out;
}

bool AcceptsConnections(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok =
      fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  if (fd >= 0) close(fd);
  return ok;
}

}  // namespace

absl::StatusOr<std::unique_ptr<ServerProcess>> ServerProcess::Start(
    const ServerProcessOptions& options) {
  std::vector<std::string> argv_strings = {options.binary};
  argv_strings.insert(argv_strings.end(), options.args.begin(),
                      options.args.end());
  std::vector<std::string> env_strings = ChildEnvironment(options.env);
  const std::vector<char*> argv = Pointers(argv_strings);
  const std::vector<char*> envp = Pointers(env_strings);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!options.log_path.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO,
                                     options.log_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, options.binary.c_str(), &actions, nullptr,
                             argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot start ", options.binary, ": ", std::strerror(rc)));
  }
  return std::unique_ptr<ServerProcess>(
      new ServerProcess(pid, options.args, options.log_path));
}

bool ServerProcess::Alive() {
  if (exited_) return false;
  int status = 0;
  if (waitpid(pid_, &status, WNOHANG) == pid_) {
    exited_ = true;
    exit_status_ = status;
  }
  return !exited_;
}

absl::Status ServerProcess::ExitedError() const {
  return absl::FailedPreconditionError(
      absl::StrCat("the server exited; its log (", log_path_, ") ends with:\n",
                   Tail(log_path_, 2000)));
}

absl::Status ServerProcess::WaitListening(int port, double timeout_s) {
  const auto end = After(timeout_s);
  while (Clock::now() < end) {
    if (!Alive()) return ExitedError();
    if (AcceptsConnections(port)) return absl::OkStatus();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return absl::DeadlineExceededError(
      absl::StrCat("the server did not listen on 127.0.0.1:", port, " within ",
                   timeout_s, " s; log ", log_path_));
}

int ServerProcess::Wait() {
  if (!exited_) {
    while (waitpid(pid_, &exit_status_, 0) < 0 && errno == EINTR) {
    }
    exited_ = true;
  }
  return ExitCode();
}

int ServerProcess::Stop(double grace_s) {
  if (Alive()) {
    kill(pid_, SIGTERM);
    const auto end = After(grace_s);
    while (Alive() && Clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (Alive()) {
      kill(pid_, SIGKILL);
      Wait();
    }
  }
  return ExitCode();
}

int ServerProcess::ExitCode() const {
  return WIFEXITED(exit_status_) ? WEXITSTATUS(exit_status_)
                                 : -WTERMSIG(exit_status_);
}

}  // namespace facetune::testing
