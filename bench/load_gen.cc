// facetune-loadgen: a closed-loop load generator for facetune-server's
// Transfer (issue #5, item 7; figures in docs/benchmarks.md).
//
//   facetune-loadgen --server-binary build/release/server/facetune-server
//       --model-repository /models --threads 2 --concurrency 1,2,8
//       --duration 10 --warmup 2 --rounds 3 --json out.json
//   facetune-loadgen --target 127.0.0.1:8080 --bundle model.ftb ...
//
// Either loads a running server (--target) or starts the real facetune-server
// binary itself on a loopback port (--server-binary, --model-repository) and
// samples its resident memory (/proc/PID/status VmRSS, VmHWM) before, during
// and after the load.
//
// Each round measures, one after the other so that they never compete for
// the CPUs:
//   1. the in-process model call: FaceModel::Transfer on the same bundle and
//      the same input (the request's Draco bytes decoded as the server
//      decodes them), with the same libtorch thread count, called back to
//      back; plus the Draco decode of the request and encode of the response
//      that the server does around it;
//   2. for each --concurrency level N: N client threads, each with one
//      outstanding Transfer at a time (closed loop) on one channel, for
//      --warmup seconds (discarded) and then --duration seconds.
// Latencies are kept per status code (exact percentiles from every sample,
// and a log-bucket histogram in the JSON). Throughput is the OK calls that
// completed inside the measured window, divided by its length. Ratios
// (overhead over the model call, throughput of N over 1) are computed within
// each round and their median over rounds is reported: the machine is shared
// and noisy, so a round's figures are only compared with the same round's.
//
// Output: a table on stdout and, with --json, every figure in a JSON file.
// Exit status: 0 on success, 1 on a setup error or when a level got fewer
// than --min-ok OK calls, 2 on a bad command line.
#include <ATen/Parallel.h>
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <malloc.h>
#include <netinet/in.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/mutex_mode.h"
#include "core/util/status_macros.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "nlohmann/json.hpp"
#include "tests/testing/test_data.h"

namespace facetune::bench {
namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// ---------------------------------------------------------------------------
// Options

struct LoadGenOptions {
  // A running server, host:port. Empty: start --server-binary.
  std::string target;
  std::string server_binary;
  std::string model_repository;
  std::string server_log;  // the started server's stdout + stderr
  // libtorch intra-op threads of the started server (--threads) and of the
  // in-process model call. 0 = the CPUs in this process's affinity mask.
  int threads = 0;
  // The started server's --workers; 0 = not passed (the server's default:
  // the CPUs in its affinity mask).
  int workers = 0;
  std::vector<std::string> server_args;  // appended to the server's argv
  // Model name and version (empty / 0: the first model ListModels returns,
  // its newest version).
  std::string model;
  int64_t version = 0;
  // Bundle of the in-process baseline; empty: <repository>/<name>/<version>/
  // model.ftb when the repository is known.
  std::string bundle;
  bool model_baseline = true;
  // The content face (empty: the ICT template from FACETUNE_DATA_DIR).
  std::string content;
  // Target style: a class name (empty: the first class that is not neutral),
  // or with --style-mesh a face whose style is used.
  std::string expression;
  std::string style_mesh;
  int input_bits = 15;  // request quantization, as the facetune CLI's default
  // OutputOptions.position_bits of the request; -1 = unset (server: 15).
  int output_bits = -1;
  // Entropy-coded meshes both ways (OutputOptions.compact); false: the
  // fixed-width default of the server and the facetune CLI.
  bool compact = false;
  std::vector<int> concurrency = {1, 2, 8};
  double duration_s = 10;
  double warmup_s = 2;
  double model_seconds = 0;  // in-process measurement; 0 = --duration
  // Sleep before each in-process call (not timed), like the server's idle
  // gap between closed-loop calls, so that the scheduler treats both alike.
  double model_gap_ms = 0;
  int rounds = 1;
  double deadline_s = 30;
  double rss_interval_s = 0.05;
  std::string json_path;
  bool print_histogram = false;
  int64_t min_ok = 0;
  // Also time the positions-only Draco codec at other bits and speeds.
  bool codec_sweep = false;
  // Alternate each in-process call with one Transfer over gRPC.
  bool paired = false;
};

int AvailableCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return 1;
  const int n = CPU_COUNT(&set);
  return n > 0 ? n : 1;
}

// ---------------------------------------------------------------------------
// Latency statistics

// Nearest-rank percentile of sorted samples; NaN when empty.
double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::nan("");
  const double rank = std::ceil(p / 100.0 * static_cast<double>(sorted.size()));
  const size_t i = static_cast<size_t>(std::max(1.0, rank)) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return std::nan("");
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Summary {
  int64_t count = 0;
  double mean = std::nan(""), p50 = std::nan(""), p90 = std::nan(""),
         p99 = std::nan(""), max = std::nan(""), min = std::nan("");
};

Summary Summarize(std::vector<double> v) {
  Summary s;
  s.count = static_cast<int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = Percentile(v, 50);
  s.p90 = Percentile(v, 90);
  s.p99 = Percentile(v, 99);
  s.min = v.front();
  s.max = v.back();
  return s;
}

Json SummaryJson(const Summary& s) {
  auto num = [](double x) { return std::isnan(x) ? Json(nullptr) : Json(x); };
  return Json{{"count", s.count},     {"mean_ms", num(s.mean)},
              {"p50_ms", num(s.p50)}, {"p90_ms", num(s.p90)},
              {"p99_ms", num(s.p99)}, {"min_ms", num(s.min)},
              {"max_ms", num(s.max)}};
}

// Log buckets, 10 per decade from 0.1 ms: upper bounds 0.1 * 10^(k/10) ms
// (~26% wide). Returns the non-empty buckets as [{le_ms, count}], the last
// one unbounded ("+Inf") past 100 s.
Json Histogram(const std::vector<double>& samples) {
  constexpr int kBuckets = 61;  // 0.1 ms .. 100 s
  std::vector<int64_t> counts(kBuckets + 1, 0);
  for (double x : samples) {
    int k =
        x <= 0.1
            ? 0
            : static_cast<int>(std::ceil(10.0 * std::log10(x / 0.1) - 1e-9));
    counts[std::clamp(k, 0, kBuckets)]++;
  }
  Json out = Json::array();
  for (int k = 0; k <= kBuckets; ++k) {
    if (counts[k] == 0) continue;
    Json le =
        k == kBuckets ? Json("+Inf") : Json(0.1 * std::pow(10.0, k / 10.0));
    out.push_back(Json{{"le_ms", le}, {"count", counts[k]}});
  }
  return out;
}

std::string CodeName(grpc::StatusCode c) {
  static constexpr const char* kNames[] = {"OK",
                                           "CANCELLED",
                                           "UNKNOWN",
                                           "INVALID_ARGUMENT",
                                           "DEADLINE_EXCEEDED",
                                           "NOT_FOUND",
                                           "ALREADY_EXISTS",
                                           "PERMISSION_DENIED",
                                           "RESOURCE_EXHAUSTED",
                                           "FAILED_PRECONDITION",
                                           "ABORTED",
                                           "OUT_OF_RANGE",
                                           "UNIMPLEMENTED",
                                           "INTERNAL",
                                           "UNAVAILABLE",
                                           "DATA_LOSS",
                                           "UNAUTHENTICATED"};
  const int i = static_cast<int>(c);
  return i >= 0 && i < 17 ? kNames[i] : absl::StrCat("CODE_", i);
}

// ---------------------------------------------------------------------------
// /proc/PID/status memory

struct ProcMemory {
  int64_t rss_kb = -1;  // VmRSS
  int64_t hwm_kb = -1;  // VmHWM (peak RSS over the process's life)
};

ProcMemory ReadProcMemory(pid_t pid) {
  ProcMemory m;
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(in, line)) {
    int64_t kb = 0;
    if (std::sscanf(line.c_str(), "VmRSS: %ld kB", &kb) == 1) m.rss_kb = kb;
    if (std::sscanf(line.c_str(), "VmHWM: %ld kB", &kb) == 1) m.hwm_kb = kb;
  }
  return m;
}

// Samples VmRSS of a process on its own thread while alive; keeps the peak.
class RssSampler {
 public:
  RssSampler(pid_t pid, double interval_s)
      : pid_(pid),
        interval_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(interval_s))),
        thread_([this] { Loop(); }) {}
  ~RssSampler() { Stop(); }
  RssSampler(const RssSampler&) = delete;
  RssSampler& operator=(const RssSampler&) = delete;

  // Stops sampling; returns the peak VmRSS seen (kB, -1 if none).
  int64_t Stop() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
    return peak_kb_;
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    while (!stop_) {
      lock.unlock();
      const int64_t kb = ReadProcMemory(pid_).rss_kb;
      lock.lock();
      peak_kb_ = std::max(peak_kb_, kb);
      cv_.wait_for(lock, interval_, [this] { return stop_; });
    }
  }

  const pid_t pid_;
  const Clock::duration interval_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  int64_t peak_kb_ = -1;
  std::thread thread_;
};

// CPU seconds (user + system, every thread) a process has used so far, from
// /proc/PID/stat (clock-tick resolution); -1 if unreadable.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/stat"));
  std::string all((std::istreambuf_iterator<char>(in)),
                  std::istreambuf_iterator<char>());
  const size_t paren = all.rfind(')');
  if (paren == std::string::npos) return -1;
  std::istringstream fields(all.substr(paren + 2));
  std::string f;
  int64_t utime = 0, stime = 0;
  // Fields 3.. after "pid (comm)": utime and stime are fields 14 and 15.
  for (int i = 3; i <= 15 && (fields >> f); ++i) {
    if (i == 14) utime = std::stoll(f);
    if (i == 15) stime = std::stoll(f);
  }
  return static_cast<double>(utime + stime) /
         static_cast<double>(sysconf(_SC_CLK_TCK));
}

double SelfCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// ---------------------------------------------------------------------------
// The started server

// A loopback TCP port that was free a moment ago.
absl::StatusOr<int> FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return absl::InternalError("socket() failed");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  close(fd);
  if (!ok) return absl::InternalError("cannot bind a loopback port");
  return ntohs(a.sin_port);
}

// The last `bytes` of a file.
std::string Tail(const std::string& path, size_t bytes) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  const std::string all = s.str();
  return all.size() <= bytes ? all : all.substr(all.size() - bytes);
}

struct ServerProcessOptions {
  std::string binary;
  std::string model_repository;
  std::string log_path;
  int threads = 1;
  int workers = 0;  // 0: not passed
  int max_inflight = 16;
  std::vector<std::string> extra_args;
};

// facetune-server started with posix_spawn on 127.0.0.1 (no health or
// metrics port, no reload); SIGTERM (then SIGKILL after 20 s) on Stop().
class ServerProcess {
 public:
  static absl::StatusOr<std::unique_ptr<ServerProcess>> Start(
      const ServerProcessOptions& o) {
    ASSIGN_OR_RETURN(const int port, FreePort());
    std::vector<std::string> args = {o.binary,
                                     "--model-repository",
                                     o.model_repository,
                                     "--host",
                                     "127.0.0.1",
                                     "--port",
                                     std::to_string(port),
                                     "--health-port",
                                     "0",
                                     "--metrics-port",
                                     "0",
                                     "--reload-seconds",
                                     "0",
                                     "--threads",
                                     std::to_string(o.threads),
                                     "--max-inflight",
                                     std::to_string(o.max_inflight)};
    if (o.workers > 0) {
      args.push_back("--workers");
      args.push_back(std::to_string(o.workers));
    }
    args.insert(args.end(), o.extra_args.begin(), o.extra_args.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO,
                                     o.log_path.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, o.binary.c_str(), &actions, nullptr,
                               argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("cannot start ", o.binary, ": ", std::strerror(rc)));
    }
    args.erase(args.begin());
    return std::unique_ptr<ServerProcess>(
        new ServerProcess(pid, port, std::move(args), o.log_path));
  }

  ~ServerProcess() { Stop(); }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  pid_t pid() const { return pid_; }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  const std::vector<std::string>& args() const { return args_; }
  const std::string& log_path() const { return log_path_; }

  // Waits until the port accepts TCP connections. gRPC's first connection
  // attempts, made while nothing listened, each waited for their timeout.
  absl::Status WaitListening(double timeout_s) {
    const auto end =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(timeout_s));
    while (Clock::now() < end) {
      if (!Alive()) {
        return absl::FailedPreconditionError(
            absl::StrCat("the server exited; its log (", log_path_,
                         ") ends with:\n", Tail(log_path_, 2000)));
      }
      const int fd = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      a.sin_port = htons(static_cast<uint16_t>(port_));
      const bool ok = fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&a),
                                         sizeof(a)) == 0;
      if (fd >= 0) close(fd);
      if (ok) return absl::OkStatus();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return absl::DeadlineExceededError(
        absl::StrCat("the server did not listen on ", address(), " within ",
                     timeout_s, " s; log ", log_path_));
  }

  // False once the process has exited (reaped).
  bool Alive() {
    if (exited_) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      exited_ = true;
      exit_status_ = status;
    }
    return !exited_;
  }

  // SIGTERM, wait up to 20 s, then SIGKILL. The exit code (-signal if
  // killed).
  int Stop() {
    if (Alive()) {
      kill(pid_, SIGTERM);
      const auto end = Clock::now() + std::chrono::seconds(20);
      while (Alive() && Clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      if (Alive()) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &exit_status_, 0);
        exited_ = true;
      }
    }
    return WIFEXITED(exit_status_) ? WEXITSTATUS(exit_status_)
                                   : -WTERMSIG(exit_status_);
  }

 private:
  ServerProcess(pid_t pid, int port, std::vector<std::string> args,
                std::string log_path)
      : pid_(pid),
        port_(port),
        args_(std::move(args)),
        log_path_(std::move(log_path)) {}

  const pid_t pid_;
  const int port_;
  const std::vector<std::string> args_;
  const std::string log_path_;
  bool exited_ = false;
  int exit_status_ = 0;
};

// ---------------------------------------------------------------------------
// The request

struct Workload {
  v1::ModelInfo info;
  v1::TransferRequest request;
  Positions content;                    // as the server decodes it
  std::optional<Positions> style_face;  // ditto, with --style-mesh
  std::string style_label;              // "class smile" / "mesh FILE"
};

// The model to load: waits until the server lists one (or `name`).
absl::StatusOr<v1::ModelInfo> WaitForModel(v1::FaceTune::Stub& stub,
                                           const std::string& name,
                                           int64_t version,
                                           ServerProcess* server,
                                           double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(timeout_s));
  grpc::Status last;
  while (Clock::now() < end) {
    if (server != nullptr && !server->Alive()) {
      return absl::FailedPreconditionError(
          absl::StrCat("the server exited; its log (", server->log_path(),
                       ") ends with:\n", Tail(server->log_path(), 2000)));
    }
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::seconds(2));
    v1::ListModelsRequest req;
    v1::ListModelsResponse resp;
    last = stub.ListModels(&ctx, req, &resp);
    if (last.ok()) {
      for (const v1::ModelInfo& m : resp.models()) {
        if ((name.empty() || m.model().name() == name) &&
            (version == 0 || m.model().version() == version)) {
          return m;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return absl::DeadlineExceededError(absl::StrCat(
      "no model ", name.empty() ? "" : absl::StrCat("'", name, "' "),
      "listed after ", timeout_s, " s (last ListModels: ",
      CodeName(last.error_code()), " ", last.error_message(), ")"));
}

absl::StatusOr<std::string> EncodeFace(const Positions& p, int bits,
                                       bool compact) {
  Mesh m;
  m.positions = p;
  DracoEncodeOptions o;
  o.method = DracoMethod::kPositionsOnly;
  o.position_bits = bits;
  o.entropy_coding = compact;
  return EncodeDraco(m, o);
}

absl::StatusOr<Positions> ReadFace(const std::string& path, int64_t vertices) {
  ASSIGN_OR_RETURN(Mesh m, ReadMesh(path));
  if (m.num_vertices() != vertices) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": ", m.num_vertices(), " vertices, the model has ", vertices));
  }
  return std::move(m.positions);
}

absl::StatusOr<Workload> MakeWorkload(const LoadGenOptions& o,
                                      v1::ModelInfo info) {
  Workload w;
  w.info = std::move(info);
  const int64_t v = w.info.vertex_count();
  const std::string content_path =
      o.content.empty() ? testing::IctDataDir() + "/neutral.obj" : o.content;
  ASSIGN_OR_RETURN(const Positions content, ReadFace(content_path, v));
  v1::TransferRequest& r = w.request;
  *r.mutable_model() = w.info.model();
  if (o.output_bits >= 0) r.mutable_output()->set_position_bits(o.output_bits);
  r.mutable_output()->set_compact(o.compact);
  ASSIGN_OR_RETURN(*r.add_contents()->mutable_draco(),
                   EncodeFace(content, o.input_bits, o.compact));
  // What the server computes on: the positions after quantization.
  ASSIGN_OR_RETURN(Mesh decoded, DecodeDraco(r.contents(0).draco()));
  w.content = std::move(decoded.positions);
  if (!o.style_mesh.empty()) {
    ASSIGN_OR_RETURN(const Positions face, ReadFace(o.style_mesh, v));
    ASSIGN_OR_RETURN(*r.mutable_style()->mutable_mesh()->mutable_draco(),
                     EncodeFace(face, o.input_bits, o.compact));
    ASSIGN_OR_RETURN(Mesh d, DecodeDraco(r.style().mesh().draco()));
    w.style_face = std::move(d.positions);
    w.style_label = absl::StrCat("mesh ", o.style_mesh);
  } else {
    std::string e = o.expression;
    if (e.empty()) {
      for (const std::string& x : w.info.expressions()) {
        if (x != "neutral") {
          e = x;
          break;
        }
      }
      if (e.empty() && !w.info.expressions().empty()) {
        e = w.info.expressions(0);
      }
    }
    r.mutable_style()->set_expression(e);
    w.style_label = absl::StrCat("class ", e);
  }
  return w;
}

// One call, checked: OK, one mesh of the model's vertex count.
absl::Status CheckOneCall(v1::FaceTune::Stub& stub, const Workload& w,
                          double deadline_s) {
  grpc::ClientContext ctx;
  ctx.set_deadline(
      std::chrono::system_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(deadline_s * 1000)));
  v1::TransferResponse resp;
  const grpc::Status s = stub.Transfer(&ctx, w.request, &resp);
  if (!s.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("first Transfer failed: ", CodeName(s.error_code()), " ",
                     s.error_message()));
  }
  if (resp.meshes_size() != 1) {
    return absl::FailedPreconditionError("Transfer returned no mesh");
  }
  ASSIGN_OR_RETURN(Mesh out, DecodeDraco(resp.meshes(0).draco()));
  if (out.num_vertices() != w.info.vertex_count()) {
    return absl::FailedPreconditionError(
        absl::StrCat("Transfer returned ", out.num_vertices(), " vertices"));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// Load

struct LevelResult {
  int concurrency = 0;
  int round = 0;
  double window_s = 0;
  std::map<grpc::StatusCode, std::vector<double>> latencies_ms;
  int64_t request_bytes = 0;   // per call
  int64_t response_bytes = 0;  // of the last OK response
  int64_t idle_rss_kb = -1, peak_rss_kb = -1, hwm_kb = -1, after_rss_kb = -1;
  // CPU seconds used in the measured window by the server (-1: unknown) and
  // by this process (the client threads).
  double server_cpu_s = -1;
  double client_cpu_s = 0;

  int64_t ok() const {
    auto it = latencies_ms.find(grpc::StatusCode::OK);
    return it == latencies_ms.end() ? 0
                                    : static_cast<int64_t>(it->second.size());
  }
  double throughput() const {
    return window_s > 0 ? static_cast<double>(ok()) / window_s : 0;
  }
};

struct LoadOptions {
  int concurrency = 1;
  double warmup_s = 2;
  double duration_s = 10;
  double deadline_s = 30;
};

// N threads, one outstanding call each, on one channel. Calls completing in
// [warm-up end, end] are recorded; none is started after the end.
LevelResult RunLoad(v1::FaceTune::Stub& stub,
                    const v1::TransferRequest& request, const LoadOptions& o,
                    pid_t server_pid) {
  const auto start = Clock::now();
  const auto warm_end = start + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(o.warmup_s));
  const auto end = warm_end + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(o.duration_s));
  struct PerThread {
    std::map<grpc::StatusCode, std::vector<double>> latencies_ms;
    int64_t response_bytes = 0;
  };
  std::vector<PerThread> per(o.concurrency);
  std::vector<std::thread> threads;
  for (int t = 0; t < o.concurrency; ++t) {
    threads.emplace_back([&, t] {
      PerThread& mine = per[t];
      while (true) {
        const auto t0 = Clock::now();
        if (t0 >= end) break;
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() +
                         std::chrono::milliseconds(
                             static_cast<int64_t>(o.deadline_s * 1000)));
        v1::TransferResponse resp;
        const grpc::Status s = stub.Transfer(&ctx, request, &resp);
        const auto t1 = Clock::now();
        if (t1 >= warm_end && t1 <= end) {
          mine.latencies_ms[s.error_code()].push_back(Ms(t1 - t0));
        }
        if (s.ok() && resp.meshes_size() > 0) {
          mine.response_bytes =
              static_cast<int64_t>(resp.meshes(0).draco().size());
        }
      }
    });
  }
  // CPU time of the window, sampled here while the client threads run.
  std::this_thread::sleep_until(warm_end);
  const double server0 = server_pid > 0 ? ProcessCpuSeconds(server_pid) : -1;
  const double client0 = SelfCpuSeconds();
  std::this_thread::sleep_until(end);
  const double server1 = server_pid > 0 ? ProcessCpuSeconds(server_pid) : -1;
  const double client1 = SelfCpuSeconds();
  for (std::thread& t : threads) t.join();
  LevelResult r;
  r.concurrency = o.concurrency;
  r.window_s = o.duration_s;
  r.server_cpu_s = server_pid > 0 ? server1 - server0 : -1;
  r.client_cpu_s = client1 - client0;
  r.request_bytes = static_cast<int64_t>(request.ByteSizeLong());
  for (PerThread& p : per) {
    for (auto& [code, v] : p.latencies_ms) {
      auto& all = r.latencies_ms[code];
      all.insert(all.end(), v.begin(), v.end());
    }
    r.response_bytes = std::max(r.response_bytes, p.response_bytes);
  }
  return r;
}

// ---------------------------------------------------------------------------
// The in-process model call

struct BaselineResult {
  int round = 0;
  std::vector<double> model_ms;      // FaceModel::Transfer
  std::vector<double> decode_ms;     // the request, as the server decodes it
  std::vector<double> encode_ms;     // EncodeDraco of the output
  std::vector<double> model_cpu_ms;  // process CPU time of each model call
  // With --paired: the Transfer over gRPC right after each in-process call
  // (OK ones).
  std::vector<double> grpc_ms;
};

// Back-to-back in-process calls (decode, model, encode) for `seconds` after
// `warmup_calls` unrecorded ones. With `stub`, each is followed by one
// Transfer over gRPC (paired: both see the same machine conditions, but the
// server has been idle for one model call before each of its calls).
absl::StatusOr<BaselineResult> RunBaseline(const FaceModel& model,
                                           const Workload& w,
                                           v1::FaceTune::Stub* stub,
                                           double deadline_s, double seconds,
                                           int warmup_calls, double gap_ms) {
  StyleSource style;
  if (w.style_face.has_value()) {
    style = StyleFromMesh{*w.style_face};
  } else {
    style = StyleFromClass{w.request.style().expression()};
  }
  DracoDecodeOptions dec;
  dec.expected_vertices = model.template_mesh().num_vertices();
  DracoEncodeOptions enc;
  enc.method = DracoMethod::kPositionsOnly;
  enc.position_bits =  // as the server encodes this request's output
      w.request.output().position_bits_set_case() ==
              v1::OutputOptions::kPositionBits
          ? w.request.output().position_bits()
          : 15;
  enc.entropy_coding = w.request.output().compact();
  BaselineResult r;
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds));
  for (int i = 0;; ++i) {
    const bool record = i >= warmup_calls;
    if (record && Clock::now() >= end) break;
    if (gap_ms > 0) {
      std::this_thread::sleep_for(
          std::chrono::microseconds(static_cast<int64_t>(gap_ms * 1000)));
    }
    const auto t0 = Clock::now();
    ASSIGN_OR_RETURN(Positions in, DecodeDracoPositionsWithTopology(
                                       w.request.contents(0).draco(),
                                       model.template_mesh(), dec));
    const std::vector<Positions> contents = {std::move(in)};
    const auto t1 = Clock::now();
    const double cpu1 = SelfCpuSeconds();
    ASSIGN_OR_RETURN(std::vector<Positions> out,
                     model.Transfer(contents, style));
    const double cpu2 = SelfCpuSeconds();
    const auto t2 = Clock::now();
    Mesh m;
    m.positions = std::move(out[0]);
    ASSIGN_OR_RETURN(std::string bytes, EncodeDraco(m, enc));
    const auto t3 = Clock::now();
    if (record) {
      r.decode_ms.push_back(Ms(t1 - t0));
      r.model_ms.push_back(Ms(t2 - t1));
      r.encode_ms.push_back(Ms(t3 - t2));
      r.model_cpu_ms.push_back(1000 * (cpu2 - cpu1));
    }
    if (stub == nullptr) continue;
    grpc::ClientContext ctx;
    ctx.set_deadline(
        std::chrono::system_clock::now() +
        std::chrono::milliseconds(static_cast<int64_t>(deadline_s * 1000)));
    v1::TransferResponse resp;
    const grpc::Status s = stub->Transfer(&ctx, w.request, &resp);
    if (record && s.ok()) r.grpc_ms.push_back(Ms(Clock::now() - t3));
  }
  return r;
}

// Positions-only encode and decode of `face` at several bits and speeds:
// what the server's Draco share would be with other encode options. Median
// of `reps` calls each, in microseconds.
Json CodecSweep(const Positions& face, int reps) {
  Json out = Json::array();
  std::printf("\nPositions-only Draco on this face (median of %d calls, us)\n",
              reps);
  std::printf("%5s %6s %8s %8s %9s %9s %9s\n", "bits", "speed", "coding",
              "bytes", "encode", "decode", "both");
  Mesh m;
  m.positions = face;
  for (int bits : {15, 14, 0}) {
    for (int speed : {0, 5, 7, 10, -1}) {
      if (speed < 0 && bits == 0) continue;  // raw float32 is never coded
      DracoEncodeOptions o;
      o.method = DracoMethod::kPositionsOnly;
      o.position_bits = bits;
      o.speed = speed < 0 ? 7 : speed;
      o.entropy_coding = speed >= 0;  // -1: fixed-width
      std::vector<double> enc, dec;
      std::string bytes;
      for (int i = 0; i < reps; ++i) {
        const auto t0 = Clock::now();
        bytes = *EncodeDraco(m, o);
        const auto t1 = Clock::now();
        const absl::StatusOr<Mesh> back = DecodeDraco(bytes);
        const auto t2 = Clock::now();
        if (!back.ok()) return out;
        enc.push_back(1000 * Ms(t1 - t0));
        dec.push_back(1000 * Ms(t2 - t1));
      }
      const double e = Median(enc), d = Median(dec);
      std::printf("%5d %6d %8s %8zu %9.0f %9.0f %9.0f\n", bits, o.speed,
                  o.entropy_coding ? "rANS" : "fixed", bytes.size(), e, d,
                  e + d);
      out.push_back(Json{{"bits", bits},
                         {"speed", o.speed},
                         {"entropy_coding", o.entropy_coding},
                         {"bytes", bytes.size()},
                         {"encode_us", e},
                         {"decode_us", d}});
    }
  }
  return out;
}

// ---------------------------------------------------------------------------
// Report

std::string F(double x, int digits = 2) {
  return std::isnan(x) ? "-" : absl::StrFormat("%.*f", digits, x);
}

Json ArchitectureJson(const BundleArchitecture& a) {
  return Json{{"channels", a.channels},
              {"content_dim", a.content_dim},
              {"style_dim", a.style_dim},
              {"hidden", a.hidden},
              {"mapping", a.mapping},
              {"spiral_length", a.spiral_length},
              {"spiral_dilation", a.spiral_dilation},
              {"hierarchy_levels", a.hierarchy_levels},
              {"hierarchy_factor", a.hierarchy_factor},
              {"linear_path", a.linear_path}};
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return absl::StrCat(a, " ", b, " ", c);
}

absl::Status Run(const LoadGenOptions& o) {
  const int threads = o.threads > 0 ? o.threads : AvailableCpus();
  const int max_c =
      *std::max_element(o.concurrency.begin(), o.concurrency.end());
  Json json;
  json["load_average_start"] = LoadAverage();
  json["cpus"] = AvailableCpus();

  // The server first: posix_spawn before this process has any threads.
  std::unique_ptr<ServerProcess> server;
  std::string address = o.target;
  if (address.empty()) {
    ServerProcessOptions so;
    so.binary = o.server_binary;
    so.model_repository = o.model_repository;
    so.log_path =
        o.server_log.empty()
            ? (std::filesystem::temp_directory_path() /
               absl::StrCat("facetune-loadgen-server-", getpid(), ".log"))
                  .string()
            : o.server_log;
    so.threads = threads;
    so.workers = o.workers;
    so.max_inflight = std::max(16, 2 * max_c);
    so.extra_args = o.server_args;
    ASSIGN_OR_RETURN(server, ServerProcess::Start(so));
    address = server->address();
    json["server"] = Json{{"binary", o.server_binary},
                          {"args", server->args()},
                          {"pid", server->pid()},
                          {"log", server->log_path()}};
  } else {
    json["server"] = Json{{"target", address}};
  }
  at::set_num_threads(threads);

  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  // Reconnect quickly if the server restarts (gRPC's default backoff starts
  // at 1 s and grows 1.6x).
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  if (server) RETURN_IF_ERROR(server->WaitListening(120));
  auto channel = grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args);
  auto stub = v1::FaceTune::NewStub(channel);
  ASSIGN_OR_RETURN(v1::ModelInfo info,
                   WaitForModel(*stub, o.model, o.version, server.get(), 120));
  ASSIGN_OR_RETURN(const Workload w, MakeWorkload(o, info));
  RETURN_IF_ERROR(CheckOneCall(*stub, w, o.deadline_s));

  // The in-process model.
  std::shared_ptr<const FaceModel> model;
  std::string bundle_path = o.bundle;
  if (o.model_baseline) {
    if (bundle_path.empty() && !o.model_repository.empty()) {
      bundle_path = absl::StrCat(o.model_repository, "/", info.model().name(),
                                 "/", info.model().version(), "/model.ftb");
    }
    if (bundle_path.empty()) {
      return absl::InvalidArgumentError(
          "the in-process baseline needs --bundle (or --model-repository); "
          "--no-model-baseline skips it");
    }
    ASSIGN_OR_RETURN(const BundleContents contents, ReadBundle(bundle_path));
    json["architecture"] = ArchitectureJson(contents.architecture);
    ASSIGN_OR_RETURN(model, FaceModel::Create(contents));
    if (model->template_mesh().num_vertices() != info.vertex_count()) {
      return absl::InvalidArgumentError(
          absl::StrCat(bundle_path, " is not the served model (",
                       model->template_mesh().num_vertices(), " vs ",
                       info.vertex_count(), " vertices)"));
    }
  }

  std::printf(
      "facetune-loadgen: %s, model '%s' v%ld (%d vertices, content %d + "
      "style %d), Transfer of %s with %s, Draco %d bits in / %s out, %s; %d "
      "threads (server and in-process)%s, %d round(s), %.1f s warm-up + %.1f "
      "s per level; load average %s\n",
      address.c_str(), info.model().name().c_str(), info.model().version(),
      info.vertex_count(), info.content_size(), info.style_size(),
      o.content.empty() ? "the ICT template" : o.content.c_str(),
      w.style_label.c_str(), o.input_bits,
      o.output_bits >= 0 ? absl::StrCat(o.output_bits, " bits").c_str()
                         : "15 bits (server default)",
      o.compact ? "entropy-coded" : "fixed-width", threads,
      o.workers > 0 ? absl::StrCat(", ", o.workers, " server workers").c_str()
                    : "",
      o.rounds, o.warmup_s, o.duration_s, LoadAverage().c_str());
  std::fflush(stdout);

  const ProcMemory idle = server ? ReadProcMemory(server->pid()) : ProcMemory{};
  std::vector<BaselineResult> baselines;
  std::vector<LevelResult> levels;
  for (int round = 1; round <= o.rounds; ++round) {
    if (model != nullptr) {
      ASSIGN_OR_RETURN(
          BaselineResult b,
          RunBaseline(*model, w, o.paired ? stub.get() : nullptr, o.deadline_s,
                      o.model_seconds > 0 ? o.model_seconds : o.duration_s, 3,
                      o.model_gap_ms));
      b.round = round;
      baselines.push_back(std::move(b));
    }
    for (int c : o.concurrency) {
      LoadOptions lo;
      lo.concurrency = c;
      lo.warmup_s = o.warmup_s;
      lo.duration_s = o.duration_s;
      lo.deadline_s = o.deadline_s;
      std::optional<RssSampler> sampler;
      int64_t before = -1;
      if (server) {
        before = ReadProcMemory(server->pid()).rss_kb;
        sampler.emplace(server->pid(), o.rss_interval_s);
      }
      LevelResult r =
          RunLoad(*stub, w.request, lo, server ? server->pid() : -1);
      r.round = round;
      if (server) {
        r.idle_rss_kb = before;
        r.peak_rss_kb = sampler->Stop();
        r.hwm_kb = ReadProcMemory(server->pid()).hwm_kb;
      }
      std::printf("  round %d, concurrency %d: %ld OK, %.2f calls/s\n", round,
                  c, r.ok(), r.throughput());
      std::fflush(stdout);
      levels.push_back(std::move(r));
    }
  }
  ProcMemory after;
  if (server) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    after = ReadProcMemory(server->pid());
  }

  // ---- Aggregates.
  Json jl = Json::array();
  std::printf(
      "\nTransfer over gRPC (latency in ms; throughput = OK calls / s)\n");
  std::printf("%-11s %-18s %7s %8s %8s %8s %8s %8s %10s\n", "concurrency",
              "code", "calls", "mean", "p50", "p90", "p99", "max",
              "throughput");
  std::map<int, double> thr_median;
  std::map<int, Summary> ok_summary;
  for (int c : o.concurrency) {
    std::map<grpc::StatusCode, std::vector<double>> pooled;
    std::vector<double> thr;
    double window = 0;
    Json rounds = Json::array();
    for (const LevelResult& r : levels) {
      if (r.concurrency != c) continue;
      for (const auto& [code, v] : r.latencies_ms) {
        pooled[code].insert(pooled[code].end(), v.begin(), v.end());
      }
      window += r.window_s;
      thr.push_back(r.throughput());
      Json jr{
          {"round", r.round},
          {"window_s", r.window_s},
          {"ok", r.ok()},
          {"throughput_per_s", r.throughput()},
          {"ok_latency",
           SummaryJson(Summarize(r.latencies_ms.count(grpc::StatusCode::OK)
                                     ? r.latencies_ms.at(grpc::StatusCode::OK)
                                     : std::vector<double>{}))},
          {"request_bytes", r.request_bytes},
          {"response_mesh_bytes", r.response_bytes},
          {"client_cpu_ms_per_call",
           r.ok() > 0 ? Json(1000 * r.client_cpu_s / r.ok()) : Json()}};
      if (r.server_cpu_s >= 0 && r.ok() > 0) {
        jr["server_cpu_ms_per_call"] = 1000 * r.server_cpu_s / r.ok();
        jr["server_cpu_utilization"] = r.server_cpu_s / r.window_s;
      }
      if (server) {
        jr["server_rss_before_kb"] = r.idle_rss_kb;
        jr["server_rss_peak_kb"] = r.peak_rss_kb;
        jr["server_vmhwm_kb"] = r.hwm_kb;
      }
      rounds.push_back(std::move(jr));
    }
    thr_median[c] = Median(thr);
    Json codes = Json::object();
    if (pooled.empty()) pooled[grpc::StatusCode::OK];
    for (const auto& [code, v] : pooled) {
      const Summary s = Summarize(v);
      if (code == grpc::StatusCode::OK) ok_summary[c] = s;
      Json js = SummaryJson(s);
      js["histogram"] = Histogram(v);
      codes[CodeName(code)] = std::move(js);
      const bool first = code == pooled.begin()->first;
      std::printf("%-11s %-18s %7ld %8s %8s %8s %8s %8s %10s\n",
                  first ? std::to_string(c).c_str() : "",
                  CodeName(code).c_str(), s.count, F(s.mean).c_str(),
                  F(s.p50).c_str(), F(s.p90).c_str(), F(s.p99).c_str(),
                  F(s.max).c_str(),
                  code == grpc::StatusCode::OK ? F(thr_median[c]).c_str() : "");
      if (o.print_histogram) {
        const Json h = Histogram(v);
        for (const Json& b : h) {
          const std::string le = b["le_ms"].is_string()
                                     ? std::string("+Inf")
                                     : F(b["le_ms"].get<double>(), 1);
          const int64_t n = b["count"].get<int64_t>();
          std::printf(
              "%31s <= %8s ms %7ld %s\n", "", le.c_str(), n,
              std::string(
                  std::min<int64_t>(60, (n * 60 + s.count - 1) / s.count), '#')
                  .c_str());
        }
      }
    }
    jl.push_back(Json{{"concurrency", c},
                      {"measured_s", window},
                      {"throughput_per_s_median", thr_median[c]},
                      {"codes", std::move(codes)},
                      {"rounds", std::move(rounds)}});
  }
  json["levels"] = std::move(jl);
  if (o.concurrency.size() > 1) std::printf("(throughput: median of rounds)\n");

  // In-process call and the share of gRPC + Draco over it, per round.
  Json targets = Json::object();
  std::vector<double> pooled_model, pooled_decode, pooled_encode, pooled_grpc;
  if (!baselines.empty()) {
    std::vector<double> overhead_p50, overhead_mean, draco_share, paired_p50,
        cpu_share, server_cpu_share, server_cpu_ms, client_cpu_ms, model_cpu_ms;
    Json jb = Json::array();
    for (const BaselineResult& b : baselines) {
      pooled_model.insert(pooled_model.end(), b.model_ms.begin(),
                          b.model_ms.end());
      pooled_decode.insert(pooled_decode.end(), b.decode_ms.begin(),
                           b.decode_ms.end());
      pooled_encode.insert(pooled_encode.end(), b.encode_ms.begin(),
                           b.encode_ms.end());
      pooled_grpc.insert(pooled_grpc.end(), b.grpc_ms.begin(), b.grpc_ms.end());
      const Summary m = Summarize(b.model_ms);
      const Summary d = Summarize(b.decode_ms);
      const Summary e = Summarize(b.encode_ms);
      const Summary g = Summarize(b.grpc_ms);
      Json jr{{"round", b.round},
              {"model", SummaryJson(m)},
              {"draco_decode", SummaryJson(d)},
              {"draco_encode", SummaryJson(e)},
              {"grpc_paired", SummaryJson(g)}};
      if (g.count > 0 && m.count > 0) {
        paired_p50.push_back(g.p50 / m.p50 - 1);
        jr["overhead_p50_paired"] = paired_p50.back();
      }
      // Against the concurrency-1 level of the same round.
      for (const LevelResult& r : levels) {
        if (r.round != b.round || r.concurrency != 1 || r.ok() == 0) continue;
        const Summary l = Summarize(r.latencies_ms.at(grpc::StatusCode::OK));
        overhead_p50.push_back(l.p50 / m.p50 - 1);
        overhead_mean.push_back(l.mean / m.mean - 1);
        draco_share.push_back((d.p50 + e.p50) / m.p50);
        jr["grpc_c1_p50_ms"] = l.p50;
        jr["overhead_p50"] = overhead_p50.back();
        // CPU time per call (robust to other processes' load): server and
        // client, over the in-process model call's.
        double model_cpu = 0;
        for (double x : b.model_cpu_ms) model_cpu += x;
        model_cpu /= std::max<size_t>(1, b.model_cpu_ms.size());
        if (r.server_cpu_s >= 0 && model_cpu > 0) {
          const double server_ms = 1000 * r.server_cpu_s / r.ok();
          const double client_ms = 1000 * r.client_cpu_s / r.ok();
          cpu_share.push_back((server_ms + client_ms) / model_cpu - 1);
          server_cpu_share.push_back(server_ms / model_cpu - 1);
          server_cpu_ms.push_back(server_ms);
          client_cpu_ms.push_back(client_ms);
          model_cpu_ms.push_back(model_cpu);
          jr["model_cpu_ms_mean"] = model_cpu;
          jr["cpu_overhead"] = cpu_share.back();
        }
      }
      jb.push_back(std::move(jr));
    }
    const Summary m = Summarize(pooled_model);
    const Summary d = Summarize(pooled_decode);
    const Summary e = Summarize(pooled_encode);
    const Summary g = Summarize(pooled_grpc);
    json["in_process"] =
        Json{{"bundle", bundle_path},          {"threads", threads},
             {"model", SummaryJson(m)},        {"draco_decode", SummaryJson(d)},
             {"draco_encode", SummaryJson(e)}, {"grpc_paired", SummaryJson(g)},
             {"rounds", std::move(jb)}};
    std::printf(
        "\nIn process (%s, %d threads; ms)%s\n", bundle_path.c_str(), threads,
        o.paired ? ", each call followed by one Transfer over gRPC" : "");
    std::printf("%-34s %7s %8s %8s %8s %8s %8s\n", "", "calls", "mean", "p50",
                "p90", "p99", "max");
    const std::pair<const char*, const Summary*> rows[] = {
        {"FaceModel::Transfer", &m},
        {"Draco decode of the request", &d},
        {"Draco encode of the response", &e},
        {"Transfer over gRPC, paired", &g}};
    for (const auto& [label, s] : rows) {
      if (s->count == 0) continue;
      std::printf("%-34s %7ld %8s %8s %8s %8s %8s\n", label, s->count,
                  F(s->mean).c_str(), F(s->p50).c_str(), F(s->p90).c_str(),
                  F(s->p99).c_str(), F(s->max, 2).c_str());
    }
    if (!overhead_p50.empty()) {
      const double share = Median(overhead_p50);
      std::printf(
          "gRPC + Draco over the model call at concurrency 1: %+.1f%% at p50 "
          "(%+.1f%% at the mean; Draco alone %.1f%%%s); median of %zu "
          "round(s); target <= 15%%: %s\n",
          100 * share, 100 * Median(overhead_mean), 100 * Median(draco_share),
          paired_p50.empty() ? ""
                             : absl::StrFormat("; paired calls: %+.1f%%",
                                               100 * Median(paired_p50))
                                   .c_str(),
          overhead_p50.size(), share <= 0.15 ? "met" : "MISSED");
      targets["overhead_c1_p50"] =
          Json{{"value", share}, {"target_max", 0.15}, {"met", share <= 0.15}};
      targets["overhead_c1_mean"] = Median(overhead_mean);
      targets["draco_share_c1"] = Median(draco_share);
      if (!paired_p50.empty()) {
        targets["overhead_c1_p50_paired"] = Median(paired_p50);
      }
    }
    if (!cpu_share.empty()) {
      std::printf(
          "CPU time per call at concurrency 1: server %.2f ms + client %.2f "
          "ms vs the in-process model call's %.2f ms: gRPC + Draco %+.1f%% "
          "(server side alone %+.1f%%); median of %zu round(s)\n",
          Median(server_cpu_ms), Median(client_cpu_ms), Median(model_cpu_ms),
          100 * Median(cpu_share), 100 * Median(server_cpu_share),
          cpu_share.size());
      targets["cpu_overhead_c1"] = Median(cpu_share);
      targets["server_cpu_overhead_c1"] = Median(server_cpu_share);
    }
  }

  // Throughput ratios per round, against concurrency 1.
  if (thr_median.count(1) > 0 && thr_median.size() > 1) {
    for (int c : o.concurrency) {
      if (c == 1) continue;
      std::vector<double> ratios;
      for (const LevelResult& r : levels) {
        if (r.concurrency != c) continue;
        for (const LevelResult& one : levels) {
          if (one.concurrency == 1 && one.round == r.round &&
              one.throughput() > 0) {
            ratios.push_back(r.throughput() / one.throughput());
          }
        }
      }
      const double ratio = Median(ratios);
      std::printf(
          "throughput, concurrency %d over 1: %.2fx (median of %zu "
          "round(s))%s\n",
          c, ratio, ratios.size(),
          c == 8 ? (ratio >= 1.7 ? "; target >= 1.7x: met"
                                 : "; target >= 1.7x: MISSED")
                 : "");
      targets[absl::StrCat("throughput_ratio_c", c)] =
          c == 8 ? Json{{"value", ratio},
                        {"target_min", 1.7},
                        {"met", ratio >= 1.7}}
                 : Json(ratio);
    }
  }

  if (server) {
    int64_t peak = -1, hwm = -1;
    for (const LevelResult& r : levels) {
      peak = std::max(peak, r.peak_rss_kb);
      hwm = std::max(hwm, r.hwm_kb);
    }
    std::printf(
        "server memory: VmRSS %.1f MiB idle before the load, %.1f MiB peak "
        "sampled under load, %.1f MiB 0.5 s after; VmHWM %.1f MiB; target <= "
        "500 "
        "MiB: %s\n",
        idle.rss_kb / 1024.0, peak / 1024.0, after.rss_kb / 1024.0,
        hwm / 1024.0, hwm >= 0 && hwm <= 500 * 1024 ? "met" : "MISSED");
    json["server_memory"] = Json{{"idle_rss_kb", idle.rss_kb},
                                 {"peak_rss_kb", peak},
                                 {"after_rss_kb", after.rss_kb},
                                 {"vmhwm_kb", hwm}};
    targets["server_vmhwm_mib"] = Json{{"value", hwm / 1024.0},
                                       {"target_max", 500},
                                       {"met", hwm >= 0 && hwm <= 500 * 1024}};
  }
  if (o.codec_sweep) json["codec_sweep"] = CodecSweep(w.content, 200);
  json["targets"] = std::move(targets);
  json["load_average_end"] = LoadAverage();
  std::printf("load average at the end: %s\n", LoadAverage().c_str());

  json["options"] =
      Json{{"threads", threads},           {"workers", o.workers},
           {"concurrency", o.concurrency}, {"duration_s", o.duration_s},
           {"warmup_s", o.warmup_s},       {"rounds", o.rounds},
           {"input_bits", o.input_bits},   {"output_bits", o.output_bits},
           {"compact", o.compact},         {"deadline_s", o.deadline_s}};
  json["workload"] = Json{
      {"model", info.model().name()},
      {"version", info.model().version()},
      {"vertices", info.vertex_count()},
      {"content_size", info.content_size()},
      {"style_size", info.style_size()},
      {"content",
       o.content.empty() ? testing::IctDataDir() + "/neutral.obj" : o.content},
      {"style", w.style_label},
      {"request_bytes", w.request.ByteSizeLong()}};

  if (server) {
    // Close the connection first: the server's drain waits for it (~1 s).
    stub.reset();
    channel.reset();
    const int rc = server->Stop();
    json["server"]["exit_code"] = rc;
    if (rc != 0) {
      std::fprintf(stderr, "the server exited with %d; log %s\n", rc,
                   server->log_path().c_str());
    }
  }
  if (!o.json_path.empty()) {
    std::ofstream out(o.json_path);
    out << json.dump(2) << "\n";
    if (!out) {
      return absl::InternalError(absl::StrCat("cannot write ", o.json_path));
    }
  }
  for (const LevelResult& r : levels) {
    if (r.ok() < o.min_ok) {
      return absl::FailedPreconditionError(
          absl::StrCat("round ", r.round, ", concurrency ", r.concurrency, ": ",
                       r.ok(), " OK calls, fewer than --min-ok ", o.min_ok));
    }
  }
  return absl::OkStatus();
}

}  // namespace
}  // namespace facetune::bench

int main(int argc, char** argv) {
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  // As facetune-server does: tensors from the heap, not fresh mmaps.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  facetune::bench::LoadGenOptions o;
  CLI::App app{
      "facetune-loadgen: closed-loop Transfer load on facetune-server (a "
      "running one, --target, or the binary started here on loopback, "
      "--server-binary) at fixed concurrency levels, against the in-process "
      "FaceModel::Transfer on the same bundle and input; latency by status "
      "code, throughput, server RSS. See docs/benchmarks.md."};
  app.add_option("--target", o.target,
                 "host:port of a running server (plaintext)");
  app.add_option("--server-binary", o.server_binary,
                 "facetune-server binary to start on 127.0.0.1");
  app.add_option("--model-repository", o.model_repository,
                 "the started server's model repository (also where the "
                 "in-process bundle is found)");
  app.add_option("--server-log", o.server_log,
                 "file for the started server's output (default: a temporary "
                 "file)");
  app.add_option("--threads", o.threads,
                 "libtorch threads of the started server (--threads) and of "
                 "the in-process call; 0 = CPUs in the affinity mask")
      ->capture_default_str();
  app.add_option("--workers", o.workers,
                 "the started server's --workers; 0 = its default")
      ->capture_default_str();
  app.add_option("--server-arg", o.server_args,
                 "extra argument for the started server (repeatable)");
  app.add_option("--model", o.model, "model name (default: the first listed)");
  app.add_option("--version", o.version, "model version (0 = newest)");
  app.add_option("--bundle", o.bundle,
                 "bundle of the in-process baseline (default: found in "
                 "--model-repository)");
  app.add_flag("!--no-model-baseline", o.model_baseline,
               "skip the in-process model call");
  app.add_option("--content", o.content,
                 "content face, any mesh file of the model's topology "
                 "(default: FACETUNE_DATA_DIR/neutral.obj, the ICT template)");
  app.add_option("--expression", o.expression,
                 "target class (default: the first that is not neutral)");
  app.add_option("--style-mesh", o.style_mesh,
                 "target style from this face instead of a class");
  app.add_option("--input-bits", o.input_bits,
                 "request position quantization (bits)")
      ->check(CLI::Range(0, 30))
      ->capture_default_str();
  app.add_flag("--compact", o.compact,
               "entropy-coded meshes both ways (OutputOptions.compact); "
               "default: fixed-width");
  app.add_option("--output-bits", o.output_bits,
                 "request OutputOptions.position_bits (0 = raw float32); -1 "
                 "= unset, the server's 15")
      ->check(CLI::Range(-1, 30))
      ->capture_default_str();
  app.add_option("--concurrency", o.concurrency,
                 "outstanding calls per level, e.g. 1,2,8")
      ->delimiter(',')
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "measured seconds per level")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--warmup", o.warmup_s, "unrecorded seconds before each level")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--model-seconds", o.model_seconds,
                 "seconds of in-process calls per round; 0 = --duration")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--model-gap-ms", o.model_gap_ms,
                 "untimed sleep before each in-process call")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--rounds", o.rounds,
                 "repetitions of (in-process, every level); ratios are per "
                 "round, then the median")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--deadline", o.deadline_s, "per-call deadline, seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--rss-interval", o.rss_interval_s,
                 "seconds between server VmRSS samples")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--json", o.json_path, "write every figure to this file");
  app.add_flag("--histogram", o.print_histogram,
               "print the latency histograms on stdout too");
  app.add_flag("--paired", o.paired,
               "follow each in-process call with one Transfer over gRPC "
               "(the server idle in between)");
  app.add_flag("--codec-sweep", o.codec_sweep,
               "also time positions-only Draco at other bits and speeds");
  app.add_option("--min-ok", o.min_ok,
                 "exit 1 when a level gets fewer OK calls")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (o.target.empty() == o.server_binary.empty()) {
    std::fprintf(stderr, "give exactly one of --target and --server-binary\n");
    return 2;
  }
  if (!o.server_binary.empty() && o.model_repository.empty()) {
    std::fprintf(stderr, "--server-binary needs --model-repository\n");
    return 2;
  }
  facetune::QuietMeshIoInfoLog();
  const absl::Status s = facetune::bench::Run(o);
  if (!s.ok()) {
    std::fprintf(stderr, "facetune-loadgen: %s\n", s.ToString().c_str());
    return 1;
  }
  return 0;
}
