// facetune-server: the gRPC service (facetune.v1.FaceTune, grpc.health.v1,
// reflection) over a model repository. Flags and environment variables in
// --help and deploy/README.md; layout and behaviour in server/README.md.
//
// Signals: SIGTERM and SIGINT are blocked in every thread from the start of
// main() (so threads that libtorch, gRPC or glog create inherit the mask) and
// taken synchronously with sigwait() on the main thread: no signal handler,
// no global state.
#include <ATen/Parallel.h>
#include <glog/logging.h>
#include <malloc.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/data/ict_synth.h"
#include "core/util/mutex_mode.h"
#include "server/auth.h"
#include "server/cpu_affinity.h"
#include "server/metrics_endpoint.h"
#include "server/model_repository.h"
#include "server/prometheus_telemetry.h"
#include "server/server.h"
#include "server/thread_defaults.h"

namespace {

namespace server = facetune::server;

constexpr char kDescription[] =
    "facetune-server: facial expression transfer over gRPC "
    "(facetune.v1.FaceTune, grpc.health.v1, server reflection).\n"
    "Every flag is also read from the environment variable FACETUNE_<NAME> "
    "(upper case, '-' -> '_'); the command line wins.\n"
    "FACETUNE_AUTH_TOKEN (environment only, never a flag): the bearer "
    "token, instead of --auth-token-file.\n"
    "SIGTERM/SIGINT: readiness NOT_SERVING, in-flight calls get "
    "--drain-seconds, exit 0.";

struct Flags {
  int port = 8080;
  int health_port = 8081;
  int metrics_port = 9090;
  std::string model_repository = "/models";
  int threads = 0;
  int max_inflight = 16;
  int max_streams = 64;
  std::string registration_prior;
  int memory_budget_mib = 384;
  int grpc_memory_mib = 128;
  int drain_seconds = 25;
  int reload_seconds = 10;
  int workers = 0;
  std::string pin_workers = "auto";
  std::string host = "0.0.0.0";
  std::string tls_cert;
  std::string tls_key;
  std::string tls_client_ca;
  bool tls_require_client_cert = false;
  std::string auth_token_file;
};

// The whole of a PEM file named by `flag`; "" for an empty name.
absl::StatusOr<std::string> ReadPem(const std::string& path, const char* flag) {
  if (path.empty()) return std::string();
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  if (!in || !(bytes << in.rdbuf())) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": cannot read ", path));
  }
  return bytes.str();
}

// --port, --health-port, --metrics-port, --model-repository.
void DefinePortAndRepositoryFlags(CLI::App* app, Flags* f) {
  app->add_option("--port", f->port,
                  "gRPC port (FaceTune, health, reflection); TLS with "
                  "--tls-cert")
      ->envname("FACETUNE_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app->add_option("--health-port", f->health_port,
                  "plaintext port with grpc.health.v1 only, for kubelet gRPC "
                  "probes (they cannot use TLS); 0 = none")
      ->envname("FACETUNE_HEALTH_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app->add_option("--metrics-port", f->metrics_port,
                  "Prometheus GET /metrics port (plain HTTP); 0 = none")
      ->envname("FACETUNE_METRICS_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app->add_option("--model-repository", f->model_repository,
                  "model repository: <dir>/<name>/<version>/model.ftb, "
                  "version a positive integer; rescanned every "
                  "--reload-seconds")
      ->envname("FACETUNE_MODEL_REPOSITORY")
      ->capture_default_str();
}

// --threads, --max-inflight, --max-streams, --drain-seconds, --reload-seconds,
// --workers,
// --pin-workers.
void DefineExecutionFlags(CLI::App* app, Flags* f) {
  app->add_option("--threads", f->threads,
                  "libtorch intra-op threads per call; 0 = max(1, CPUs / "
                  "--workers), CPUs = this process's affinity mask (1 when "
                  "--workers is the CPU count)")
      ->envname("FACETUNE_THREADS")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app->add_option("--max-inflight", f->max_inflight,
                  "FaceTune calls executing at once; more get "
                  "RESOURCE_EXHAUSTED")
      ->envname("FACETUNE_MAX_INFLIGHT")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app->add_option("--max-streams", f->max_streams,
                  "Retarget streams open at once; more get "
                  "RESOURCE_EXHAUSTED (each holds its session in the memory "
                  "budget and its model version across reloads)")
      ->envname("FACETUNE_MAX_STREAMS")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  app->add_option("--registration-prior", f->registration_prior,
                  "ICT-FaceKit data directory (neutral.obj, identity/): the "
                  "shape prior of Register; empty: Register is "
                  "FAILED_PRECONDITION")
      ->envname("FACETUNE_REGISTRATION_PRIOR");
  app->add_option("--drain-seconds", f->drain_seconds,
                  "after SIGTERM/SIGINT, seconds in-flight calls get before "
                  "they are cancelled")
      ->envname("FACETUNE_DRAIN_SECONDS")
      ->check(CLI::Range(0, 3600))
      ->capture_default_str();
  app->add_option("--reload-seconds", f->reload_seconds,
                  "seconds between model repository rescans (hot reload); "
                  "0 = load once")
      ->envname("FACETUNE_RELOAD_SECONDS")
      ->check(CLI::Range(0, 86400))
      ->capture_default_str();
  app->add_option("--workers", f->workers,
                  "threads that run admitted calls (gRPC's own threads only "
                  "admit them); 0 = the CPUs in this process's affinity mask "
                  "(a cgroup CPU quota is not seen: pass the CPU limit)")
      ->envname("FACETUNE_WORKERS")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app->add_option("--pin-workers", f->pin_workers,
                  "pin each worker (and its intra-op threads) to its own "
                  "CPUs of the affinity mask: auto = only when workers x "
                  "threads equals the CPUs in the mask (the process owns "
                  "them: taskset, cpuset, Kubernetes' static CPU manager), "
                  "on = always, off = never")
      ->envname("FACETUNE_PIN_WORKERS")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
}

// --host, --tls-*, --auth-token-file.
void DefineHostAndSecurityFlags(CLI::App* app, Flags* f) {
  app->add_option("--host", f->host, "address to listen on (every port)")
      ->envname("FACETUNE_HOST")
      ->capture_default_str();
  app->add_option("--tls-cert", f->tls_cert,
                  "PEM certificate chain: TLS on --port (needs --tls-key); "
                  "unset = plaintext")
      ->envname("FACETUNE_TLS_CERT");
  app->add_option("--tls-key", f->tls_key, "PEM private key of --tls-cert")
      ->envname("FACETUNE_TLS_KEY");
  app->add_option("--tls-client-ca", f->tls_client_ca,
                  "PEM CA bundle: client certificates are requested and "
                  "verified against it (mTLS)")
      ->envname("FACETUNE_TLS_CLIENT_CA");
  app->add_flag("--tls-require-client-cert", f->tls_require_client_cert,
                "refuse TLS clients without a valid certificate (needs "
                "--tls-client-ca)")
      ->envname("FACETUNE_TLS_REQUIRE_CLIENT_CERT");
  app->add_option("--auth-token-file", f->auth_token_file,
                  "file holding the bearer token FaceTune calls must send as "
                  "'authorization: Bearer <token>' (health and reflection stay "
                  "open); unset and no FACETUNE_AUTH_TOKEN = no auth")
      ->envname("FACETUNE_AUTH_TOKEN_FILE");
}

// Every flag, bound to `f`, with its FACETUNE_<NAME> environment variable, in
// --help order.
// --memory-budget-mib, --grpc-memory-mib.
void DefineMemoryFlags(CLI::App* app, Flags* f) {
  app->add_option("--memory-budget-mib", f->memory_budget_mib,
                  "MiB that admitted calls may hold at once (requests, "
                  "decoded meshes, the model's working tensors); beyond it "
                  "calls get RESOURCE_EXHAUSTED. Must hold one 65 MiB "
                  "message. See server/README.md, Memory")
      ->envname("FACETUNE_MEMORY_BUDGET_MIB")
      ->check(CLI::Range(65, 1 << 20))
      ->capture_default_str();
  app->add_option("--grpc-memory-mib", f->grpc_memory_mib,
                  "MiB of gRPC's memory quota for connections (buffers of "
                  "messages still arriving); near it gRPC slows senders")
      ->envname("FACETUNE_GRPC_MEMORY_MIB")
      ->check(CLI::Range(8, 1 << 20))
      ->capture_default_str();
}

void DefineFlags(CLI::App* app, Flags* f) {
  DefinePortAndRepositoryFlags(app, f);
  DefineExecutionFlags(app, f);
  DefineMemoryFlags(app, f);
  DefineHostAndSecurityFlags(app, f);
}

// Large tensors come from the heap, not fresh mmaps that are unmapped and
// page-faulted again on every call.
void TuneMalloc() {
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  // Setting the mmap threshold by hand turns glibc's dynamic thresholds off
  // and leaves its trim threshold at the 128 KiB default, so freed tensor
  // memory would go back to the kernel after every call and be
  // page-faulted in again: page faults were 10% of the server's profile.
  // With the trim threshold (measured via MALLOC_TRIM_THRESHOLD_,
  // docs/performance.md "Service"): kernel time 29.9% -> 4.7%, server CPU per
  // call 6.2 -> 4.2 ms (4.6 -> 3.9 ms in a second run), RSS unchanged.
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // glibc's per-thread arenas are kept (no M_ARENA_MAX): with the trim
  // threshold above, a worker's own arena runs the model as fast as the main
  // thread (BM_BundleTransferOnWorker), while one arena for every thread
  // serializes concurrent calls on its lock: at concurrency 8, 299 / 326 /
  // 337 calls/s with one arena against 342 / 395 / 410 with per-thread arenas,
  // VmHWM 302 and 318 MiB (docs/performance.md "Service").
}

// Blocks SIGTERM and SIGINT in the calling thread (and so in every thread
// started after it); returns that set for sigwait().
sigset_t BlockTerminationSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// The CPUs and threads the server runs on.
struct CpuPlan {
  // CPUs this process may run on (the affinity mask; a cgroup CPU quota is
  // not visible here: deployments pass --workers from limits.cpu and
  // --threads 1). The workers are pinned to these too (--pin-workers).
  std::vector<int> mask;
  int cpus = 1;  // max(1, mask.size())
  server::ThreadCounts counts;
};

CpuPlan PlanCpus(const Flags& f) {
  CpuPlan plan;
  plan.mask = server::AffinityCpus();
  plan.cpus = std::max(1, static_cast<int>(plan.mask.size()));
  plan.counts = server::ResolveThreadCounts(plan.cpus, f.workers, f.threads);
  return plan;
}

void LogStarting(const Flags& f, const CpuPlan& plan) {
  LOG(INFO) << "facetune-server starting: port " << f.port << ", health port "
            << f.health_port << ", model repository " << f.model_repository
            << ", " << plan.counts.workers << " worker(s)"
            << (f.workers > 0 ? "" : " (default: the CPUs)") << " x "
            << plan.counts.threads << " libtorch intra-op thread(s)"
            << (f.threads > 0 ? "" : " (default: max(1, CPUs / workers))")
            << ", " << plan.cpus << " CPUs in the affinity mask, --pin-workers "
            << f.pin_workers << ", max in-flight " << f.max_inflight
            << ", max streams " << f.max_streams << ", memory budget "
            << f.memory_budget_mib << " MiB + gRPC " << f.grpc_memory_mib
            << " MiB"
            << ", drain " << f.drain_seconds << " s, reload every "
            << f.reload_seconds << " s";
}

// The TLS material (--tls-*) and the bearer token (--auth-token-file or
// FACETUNE_AUTH_TOKEN) into `so`.
absl::Status ReadCredentials(const Flags& f, server::ServerOptions* so) {
  auto cert = ReadPem(f.tls_cert, "--tls-cert");
  auto key = ReadPem(f.tls_key, "--tls-key");
  auto ca = ReadPem(f.tls_client_ca, "--tls-client-ca");
  for (const auto* r : {&cert, &key, &ca}) {
    if (!r->ok()) return r->status();
  }
  so->tls.cert_chain_pem = *std::move(cert);
  so->tls.private_key_pem = *std::move(key);
  so->tls.client_ca_pem = *std::move(ca);
  so->tls.require_client_cert = f.tls_require_client_cert;
  absl::StatusOr<std::string> token = server::LoadBearerToken(
      f.auth_token_file, std::getenv("FACETUNE_AUTH_TOKEN"));
  if (!token.ok()) return token.status();
  so->service.bearer_token = *std::move(token);
  return absl::OkStatus();
}

// The GET /metrics endpoint over `metrics`; null for --metrics-port 0.
absl::StatusOr<std::unique_ptr<server::MetricsEndpoint>> StartMetricsEndpoint(
    const Flags& f, server::PrometheusTelemetry* metrics) {
  if (f.metrics_port == 0) return nullptr;
  server::MetricsEndpointOptions mo;
  mo.host = f.host;
  mo.port = f.metrics_port;
  return server::MetricsEndpoint::Start(
      mo, [metrics] { return metrics->Render(); });
}

// Opens --model-repository (the first load included) and logs what loaded.
absl::StatusOr<std::unique_ptr<server::ModelRepository>> OpenRepository(
    const Flags& f) {
  server::ModelRepositoryOptions ro;
  ro.root = f.model_repository;
  ro.poll_interval = std::chrono::seconds(f.reload_seconds);
  const auto load_start = std::chrono::steady_clock::now();
  auto repo = server::ModelRepository::Create(ro);
  if (!repo.ok()) return repo.status();
  LOG(INFO) << (*repo)->size() << " model version(s) loaded in "
            << std::chrono::duration_cast<std::chrono::milliseconds>(
                   std::chrono::steady_clock::now() - load_start)
                   .count()
            << " ms"
            << ((*repo)->size() == 0 ? "; not ready until one is published"
                                     : "");
  return repo;
}

// The listening addresses (--host, --port, --health-port) into `so`.
void SetAddresses(const Flags& f, server::ServerOptions* so) {
  so->address = absl::StrCat(f.host, ":", f.port);
  if (f.health_port != 0 && f.health_port != f.port) {
    so->health_address = absl::StrCat(f.host, ":", f.health_port);
  }
  if (so->tls.enabled() && so->health_address.empty()) {
    LOG(WARNING) << "TLS is on and there is no --health-port: kubelet gRPC "
                    "probes cannot use TLS";
  }
}

// What each worker runs first on its own thread. OpenMP's thread count is
// per thread: at::set_num_threads in main set the main thread's; the
// workers, which run the model, need it too. Pinned, a worker keeps its
// CPU's caches and is not moved between calls (server/cpu_affinity.h); its
// OpenMP threads, started after, inherit the mask.
std::function<void(int)> MakeWorkerInit(const CpuPlan& plan,
                                        server::PinWorkers pin) {
  return [threads = plan.counts.threads, workers = plan.counts.workers, pin,
          mask = plan.mask](int worker) {
    const std::vector<int> cpus =
        server::WorkerCpus(pin, worker, workers, threads, mask);
    if (!cpus.empty()) {
      const absl::Status pinned = server::PinCurrentThread(cpus);
      if (pinned.ok()) {
        LOG(INFO) << "worker " << worker << " pinned to CPU(s) "
                  << absl::StrJoin(cpus, ",");
      } else {
        LOG(WARNING) << "worker " << worker << " left unpinned: " << pinned;
      }
    }
    at::set_num_threads(threads);
  };
}

void LogListening(const Flags& f, const server::ServerOptions& so,
                  const server::Server& grpc_server,
                  const server::MetricsEndpoint* metrics_endpoint) {
  LOG(INFO) << "listening on " << f.host << ":" << grpc_server.port()
            << (so.health_address.empty()
                    ? std::string()
                    : absl::StrCat(", health on ", f.host, ":",
                                   grpc_server.health_port()))
            << (metrics_endpoint == nullptr
                    ? std::string()
                    : absl::StrCat(", metrics on http://", f.host, ":",
                                   metrics_endpoint->port(), "/metrics"))
            << "; TLS "
            << (!so.tls.enabled()            ? "off"
                : so.tls.require_client_cert ? "on, client certificate required"
                : !so.tls.client_ca_pem.empty()
                    ? "on, client certificates verified"
                    : "on")
            << ", bearer-token auth "
            << (so.service.bearer_token.empty() ? "off" : "on")
            << "; ready: " << (grpc_server.ready() ? "yes" : "no");
}

// Waits for SIGTERM or SIGINT, then drains: readiness NOT_SERVING, in-flight
// calls get `drain_seconds`, the repository's poll thread stops.
void RunUntilSignal(const sigset_t& signals, int drain_seconds,
                    server::Server* grpc_server,
                    server::ModelRepository* repo) {
  int sig = 0;
  sigwait(&signals, &sig);
  LOG(INFO) << "received " << (sig == SIGTERM ? "SIGTERM" : "SIGINT")
            << ": readiness NOT_SERVING, draining "
            << grpc_server->service().inflight()
            << " in-flight call(s) for up to " << drain_seconds << " s";
  const auto drain_start = std::chrono::steady_clock::now();
  grpc_server->Shutdown(std::chrono::system_clock::now() +
                        std::chrono::seconds(drain_seconds));
  repo->Stop();
  LOG(INFO) << "stopped after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(
                   std::chrono::steady_clock::now() - drain_start)
                   .count()
            << " ms of drain; exit 0";
}

}  // namespace

int main(int argc, char** argv) {
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  TuneMalloc();
  const sigset_t signals = BlockTerminationSignals();

  Flags f;
  CLI::App app{kDescription};
  DefineFlags(&app, &f);
  CLI11_PARSE(app, argc, argv);

  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);

  const CpuPlan plan = PlanCpus(f);
  at::set_num_threads(plan.counts.threads);
  LogStarting(f, plan);

  server::ServerOptions so;
  if (absl::Status read = ReadCredentials(f, &so); !read.ok()) {
    LOG(ERROR) << read;
    return 1;
  }
  // Before the repository: it reports model loads from its poll thread.
  server::PrometheusTelemetry metrics;
  auto metrics_endpoint = StartMetricsEndpoint(f, &metrics);
  if (!metrics_endpoint.ok()) {
    LOG(ERROR) << metrics_endpoint.status();
    return 1;
  }
  auto repo = OpenRepository(f);
  if (!repo.ok()) {
    LOG(ERROR) << "cannot open the model repository: " << repo.status();
    return 1;
  }
  SetAddresses(f, &so);
  so.service.max_inflight = f.max_inflight;
  so.service.max_streams = f.max_streams;
  if (!f.registration_prior.empty()) {
    absl::StatusOr<facetune::IctModel> prior =
        facetune::LoadIctModel(f.registration_prior, 2);
    if (!prior.ok()) {
      LOG(ERROR) << "--registration-prior: " << prior.status();
      return 1;
    }
    so.service.registration_prior =
        std::make_shared<const facetune::IctModel>(*std::move(prior));
  }
  so.service.memory_budget_bytes = int64_t{f.memory_budget_mib} << 20;
  so.transport_memory_bytes = int64_t{f.grpc_memory_mib} << 20;
  so.service.workers = plan.counts.workers;
  so.service.worker_init = MakeWorkerInit(
      plan, *server::ParsePinWorkers(f.pin_workers));  // checked by CLI11
  auto grpc_server = server::Server::Start(repo->get(), so, &metrics);
  if (!grpc_server.ok()) {
    LOG(ERROR) << grpc_server.status();
    return 1;
  }
  LogListening(f, so, **grpc_server, metrics_endpoint->get());
  RunUntilSignal(signals, f.drain_seconds, grpc_server->get(), repo->get());
  grpc_server->reset();
  return 0;
}
