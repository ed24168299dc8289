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
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/util/mutex_mode.h"
#include "server/auth.h"
#include "server/cpu_affinity.h"
#include "server/metrics_endpoint.h"
#include "server/model_repository.h"
#include "server/prometheus_metrics.h"
#include "server/server.h"
#include "server/thread_defaults.h"

namespace {

struct Flags {
  int port = 8080;
  int health_port = 8081;
  int metrics_port = 9090;
  std::string model_repository = "/models";
  int threads = 0;
  int max_inflight = 16;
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

}  // namespace

int main(int argc, char** argv) {
  facetune::DisableMutexDeadlockDetection();  // core/util/mutex_mode.h
  // Large tensors come from the heap, not fresh mmaps that are unmapped and
  // page-faulted again on every call.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  // Setting the mmap threshold by hand turns glibc's dynamic thresholds off
  // and leaves its trim threshold at the 128 KiB default, so freed tensor
  // memory went back to the kernel after every call and was page-faulted in
  // again: page faults were 10% of the server's profile.
  // With the trim threshold (measured via MALLOC_TRIM_THRESHOLD_,
  // docs/benchmarks.md "Service"): kernel time 29.9% -> 4.7%, server CPU per
  // call 6.2 -> 4.2 ms (4.6 -> 3.9 ms in a second run), RSS unchanged.
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // glibc's per-thread arenas are kept (no M_ARENA_MAX): with the trim
  // threshold above, a worker's own arena runs the model as fast as the main
  // thread (BM_BundleTransferOnWorker), while one arena for every thread
  // serialized concurrent calls on its lock: at concurrency 8, 299 / 326 /
  // 337 calls/s with one arena against 342 / 395 / 410 without the limit,
  // VmHWM 302 -> 318 MiB (docs/benchmarks.md, session 6).

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  Flags f;
  CLI::App app{
      "facetune-server: facial expression transfer over gRPC "
      "(facetune.v1.FaceTune, grpc.health.v1, server reflection).\n"
      "Every flag is also read from the environment variable FACETUNE_<NAME> "
      "(upper case, '-' -> '_'); the command line wins.\n"
      "FACETUNE_AUTH_TOKEN (environment only, never a flag): the bearer "
      "token, instead of --auth-token-file.\n"
      "SIGTERM/SIGINT: readiness NOT_SERVING, in-flight calls get "
      "--drain-seconds, exit 0."};
  app.add_option("--port", f.port,
                 "gRPC port (FaceTune, health, reflection); TLS with "
                 "--tls-cert")
      ->envname("FACETUNE_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--health-port", f.health_port,
                 "plaintext port with grpc.health.v1 only, for kubelet gRPC "
                 "probes (they cannot use TLS); 0 = none")
      ->envname("FACETUNE_HEALTH_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--metrics-port", f.metrics_port,
                 "Prometheus GET /metrics port (plain HTTP); 0 = none")
      ->envname("FACETUNE_METRICS_PORT")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--model-repository", f.model_repository,
                 "model repository: <dir>/<name>/<version>/model.ftb, "
                 "version a positive integer; rescanned every "
                 "--reload-seconds")
      ->envname("FACETUNE_MODEL_REPOSITORY")
      ->capture_default_str();
  app.add_option("--threads", f.threads,
                 "libtorch intra-op threads per call; 0 = max(1, CPUs / "
                 "--workers), CPUs = this process's affinity mask (1 when "
                 "--workers is the CPU count)")
      ->envname("FACETUNE_THREADS")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--max-inflight", f.max_inflight,
                 "FaceTune calls executing at once; more get "
                 "RESOURCE_EXHAUSTED")
      ->envname("FACETUNE_MAX_INFLIGHT")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--drain-seconds", f.drain_seconds,
                 "after SIGTERM/SIGINT, seconds in-flight calls get before "
                 "they are cancelled")
      ->envname("FACETUNE_DRAIN_SECONDS")
      ->check(CLI::Range(0, 3600))
      ->capture_default_str();
  app.add_option("--reload-seconds", f.reload_seconds,
                 "seconds between model repository rescans (hot reload); "
                 "0 = load once")
      ->envname("FACETUNE_RELOAD_SECONDS")
      ->check(CLI::Range(0, 86400))
      ->capture_default_str();
  app.add_option("--workers", f.workers,
                 "threads that run admitted calls (gRPC's own threads only "
                 "admit them); 0 = the CPUs in this process's affinity mask "
                 "(a cgroup CPU quota is not seen: pass the CPU limit)")
      ->envname("FACETUNE_WORKERS")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--pin-workers", f.pin_workers,
                 "pin each worker (and its intra-op threads) to its own "
                 "CPUs of the affinity mask: auto = only when workers x "
                 "threads equals the CPUs in the mask (the process owns "
                 "them: taskset, cpuset, Kubernetes' static CPU manager), "
                 "on = always, off = never")
      ->envname("FACETUNE_PIN_WORKERS")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  app.add_option("--host", f.host, "address to listen on (every port)")
      ->envname("FACETUNE_HOST")
      ->capture_default_str();
  app.add_option("--tls-cert", f.tls_cert,
                 "PEM certificate chain: TLS on --port (needs --tls-key); "
                 "unset = plaintext")
      ->envname("FACETUNE_TLS_CERT");
  app.add_option("--tls-key", f.tls_key, "PEM private key of --tls-cert")
      ->envname("FACETUNE_TLS_KEY");
  app.add_option("--tls-client-ca", f.tls_client_ca,
                 "PEM CA bundle: client certificates are requested and "
                 "verified against it (mTLS)")
      ->envname("FACETUNE_TLS_CLIENT_CA");
  app.add_flag("--tls-require-client-cert", f.tls_require_client_cert,
               "refuse TLS clients without a valid certificate (needs "
               "--tls-client-ca)")
      ->envname("FACETUNE_TLS_REQUIRE_CLIENT_CERT");
  app.add_option("--auth-token-file", f.auth_token_file,
                 "file holding the bearer token FaceTune calls must send as "
                 "'authorization: Bearer <token>' (health and reflection stay "
                 "open); unset and no FACETUNE_AUTH_TOKEN = no auth")
      ->envname("FACETUNE_AUTH_TOKEN_FILE");
  CLI11_PARSE(app, argc, argv);

  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);

  // CPUs this process may run on (the affinity mask; a cgroup CPU quota is
  // not visible here: deployments pass --workers from limits.cpu and
  // --threads 1). The workers are pinned to these too (--pin-workers).
  const std::vector<int> mask = facetune::server::AffinityCpus();
  const int cpus = std::max(1, static_cast<int>(mask.size()));
  const facetune::server::ThreadCounts counts =
      facetune::server::ResolveThreadCounts(cpus, f.workers, f.threads);
  at::set_num_threads(counts.threads);
  LOG(INFO) << "facetune-server starting: port " << f.port << ", health port "
            << f.health_port << ", model repository " << f.model_repository
            << ", " << counts.workers << " worker(s)"
            << (f.workers > 0 ? "" : " (default: the CPUs)") << " x "
            << counts.threads << " libtorch intra-op thread(s)"
            << (f.threads > 0 ? "" : " (default: max(1, CPUs / workers))")
            << ", " << cpus << " CPUs in the affinity mask, --pin-workers "
            << f.pin_workers << ", max in-flight " << f.max_inflight
            << ", drain " << f.drain_seconds << " s, reload every "
            << f.reload_seconds << " s";

  facetune::server::ServerOptions so;
  {
    auto cert = ReadPem(f.tls_cert, "--tls-cert");
    auto key = ReadPem(f.tls_key, "--tls-key");
    auto ca = ReadPem(f.tls_client_ca, "--tls-client-ca");
    for (const auto* r : {&cert, &key, &ca}) {
      if (!r->ok()) {
        LOG(ERROR) << r->status();
        return 1;
      }
    }
    so.tls.cert_chain_pem = *std::move(cert);
    so.tls.private_key_pem = *std::move(key);
    so.tls.client_ca_pem = *std::move(ca);
    so.tls.require_client_cert = f.tls_require_client_cert;
  }
  absl::StatusOr<std::string> token = facetune::server::LoadBearerToken(
      f.auth_token_file, std::getenv("FACETUNE_AUTH_TOKEN"));
  if (!token.ok()) {
    LOG(ERROR) << token.status();
    return 1;
  }
  so.service.bearer_token = *std::move(token);

  // Before the repository: it reports model loads from its poll thread.
  facetune::server::PrometheusMetrics metrics;
  std::unique_ptr<facetune::server::MetricsEndpoint> metrics_endpoint;
  if (f.metrics_port != 0) {
    facetune::server::MetricsEndpointOptions mo;
    mo.host = f.host;
    mo.port = f.metrics_port;
    auto e = facetune::server::MetricsEndpoint::Start(
        mo, [&metrics] { return metrics.Render(); });
    if (!e.ok()) {
      LOG(ERROR) << e.status();
      return 1;
    }
    metrics_endpoint = *std::move(e);
  }

  facetune::server::ModelRepositoryOptions ro;
  ro.root = f.model_repository;
  ro.poll_interval = std::chrono::seconds(f.reload_seconds);
  const auto load_start = std::chrono::steady_clock::now();
  auto repo = facetune::server::ModelRepository::Create(ro);
  if (!repo.ok()) {
    LOG(ERROR) << "cannot open the model repository: " << repo.status();
    return 1;
  }
  LOG(INFO) << (*repo)->size() << " model version(s) loaded in "
            << std::chrono::duration_cast<std::chrono::milliseconds>(
                   std::chrono::steady_clock::now() - load_start)
                   .count()
            << " ms"
            << ((*repo)->size() == 0 ? "; not ready until one is published"
                                     : "");

  so.address = absl::StrCat(f.host, ":", f.port);
  if (f.health_port != 0 && f.health_port != f.port) {
    so.health_address = absl::StrCat(f.host, ":", f.health_port);
  }
  if (so.tls.enabled() && so.health_address.empty()) {
    LOG(WARNING) << "TLS is on and there is no --health-port: kubelet gRPC "
                    "probes cannot use TLS";
  }
  so.service.max_inflight = f.max_inflight;
  so.service.workers = counts.workers;
  // OpenMP's thread count is per thread: at::set_num_threads above set the
  // main thread's; the workers, which run the model, need it too.
  // Pinned, a worker keeps its CPU's caches and is not moved between calls
  // (server/cpu_affinity.h); its OpenMP threads, started after, inherit the
  // mask.
  const facetune::server::PinWorkers pin =
      *facetune::server::ParsePinWorkers(f.pin_workers);  // checked by CLI11
  so.service.worker_init = [threads = counts.threads, workers = counts.workers,
                            pin, mask](int worker) {
    const std::vector<int> cpus =
        facetune::server::WorkerCpus(pin, worker, workers, threads, mask);
    if (!cpus.empty()) {
      const absl::Status pinned = facetune::server::PinCurrentThread(cpus);
      if (pinned.ok()) {
        LOG(INFO) << "worker " << worker << " pinned to CPU(s) "
                  << absl::StrJoin(cpus, ",");
      } else {
        LOG(WARNING) << "worker " << worker << " left unpinned: " << pinned;
      }
    }
    at::set_num_threads(threads);
  };
  auto server = facetune::server::Server::Start(repo->get(), so, &metrics);
  if (!server.ok()) {
    LOG(ERROR) << server.status();
    return 1;
  }
  LOG(INFO) << "listening on " << f.host << ":" << (*server)->port()
            << (so.health_address.empty()
                    ? std::string()
                    : absl::StrCat(", health on ", f.host, ":",
                                   (*server)->health_port()))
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
            << "; ready: " << ((*server)->ready() ? "yes" : "no");

  int sig = 0;
  sigwait(&signals, &sig);
  LOG(INFO) << "received " << (sig == SIGTERM ? "SIGTERM" : "SIGINT")
            << ": readiness NOT_SERVING, draining "
            << (*server)->service().inflight()
            << " in-flight call(s) for up to " << f.drain_seconds << " s";
  const auto drain_start = std::chrono::steady_clock::now();
  (*server)->Shutdown(std::chrono::system_clock::now() +
                      std::chrono::seconds(f.drain_seconds));
  (*repo)->Stop();
  LOG(INFO) << "stopped after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(
                   std::chrono::steady_clock::now() - drain_start)
                   .count()
            << " ms of drain; exit 0";
  server->reset();
  return 0;
}
