#include "bench/load_gen_run.h"

#include <ATen/Parallel.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bench/latency_stats.h"
#include "bench/load_gen_baseline.h"
#include "bench/load_gen_loop.h"
#include "bench/load_gen_report.h"
#include "bench/load_gen_server.h"
#include "bench/load_gen_stream.h"
#include "bench/load_gen_workload.h"
#include "bench/proc_stats.h"
#include "core/util/status_macros.h"
#include "tests/testing/free_port.h"
#include "tests/testing/server_process.h"

namespace facetune::bench {
namespace {

// What the rounds measured.
struct Measurements {
  std::vector<BaselineResult> baselines;
  std::vector<LevelResult> levels;
};

// The started server's memory before the load and 0.5 s after it.
struct ServerMemory {
  ProcMemory idle;
  ProcMemory after;
};

void PrintBanner(const LoadGenOptions& o, const std::string& address,
                 const Workload& w, int threads) {
  const v1::ModelInfo& info = w.info;
  std::printf(
      "facetune-loadgen: %s, model '%s' v%ld (%d vertices, content %d + "
      "style %d), Transfer of %s with %s, Draco %d bits in / %s out, %s; %d "
      "threads (server and in-process)%s, %d round(s), %.1f s warm-up + %.1f "
      "s per level; load average %s\n",
      address.c_str(), info.model().name().c_str(), info.model().version(),
      info.vertex_count(), info.content_size(), info.style_size(),
      o.content.empty() ? "the ICT template" : o.content.c_str(),
      w.style_label.c_str(), o.input_bits,
      o.output_bits
          ? absl::StrCat(*o.output_bits, " bits").c_str()
          : absl::StrCat(kServerOutputBits, " bits (server default)").c_str(),
      o.compact ? "entropy-coded" : "fixed-width", threads,
      o.workers > 0 ? absl::StrCat(", ", o.workers, " server workers").c_str()
                    : "",
      o.rounds, o.warmup_s, o.duration_s, LoadAverage().c_str());
  std::fflush(stdout);
}

// Concurrency `c` of round `round`, with the started server's memory.
LevelResult MeasureLevel(const LoadGenOptions& o, v1::FaceTune::Stub& stub,
                         const Workload& w, testing::ServerProcess* server,
                         int c, int round) {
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
  LevelResult r = RunLoad(stub, w.request, lo, server ? server->pid() : -1);
  r.round = round;
  if (server) {
    r.idle_rss_kb = before;
    r.peak_rss_kb = sampler->Stop();
    r.hwm_kb = ReadProcMemory(server->pid()).hwm_kb;
  }
  std::printf("  round %d, concurrency %d: %ld OK, %.2f calls/s\n", round, c,
              r.ok(), r.throughput());
  std::fflush(stdout);
  return r;
}

// Every round: the in-process baseline (with `model`), then each level.
absl::StatusOr<Measurements> MeasureRounds(const LoadGenOptions& o,
                                           v1::FaceTune::Stub& stub,
                                           const Workload& w,
                                           const FaceModel* model,
                                           testing::ServerProcess* server) {
  Measurements m;
  for (int round = 1; round <= o.rounds; ++round) {
    if (model != nullptr) {
      ASSIGN_OR_RETURN(
          BaselineResult b,
          RunBaseline(*model, w, o.paired ? &stub : nullptr, o.deadline_s,
                      o.model_seconds > 0 ? o.model_seconds : o.duration_s, 3,
                      o.model_gap_ms));
      b.round = round;
      m.baselines.push_back(std::move(b));
    }
    for (int c : o.concurrency) {
      m.levels.push_back(MeasureLevel(o, stub, w, server, c, round));
    }
  }
  return m;
}

absl::Status WriteJson(const std::string& path, const Json& json) {
  std::ofstream out(path);
  out << json.dump(2) << "\n";
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

absl::Status CheckMinOk(const LoadGenOptions& o,
                        const std::vector<LevelResult>& levels) {
  for (const LevelResult& r : levels) {
    if (r.ok() < o.min_ok) {
      return absl::FailedPreconditionError(
          absl::StrCat("round ", r.round, ", concurrency ", r.concurrency, ": ",
                       r.ok(), " OK calls, fewer than --min-ok ", o.min_ok));
    }
  }
  return absl::OkStatus();
}

// The tables on stdout and every figure in `json`; `memory` is null
// without a started server.
void Report(const LoadGenOptions& o, const Measurements& m, const Workload& w,
            const std::string& bundle_path, int threads,
            const ServerMemory* memory, Json& json) {
  const std::map<int, double> throughput_median =
      ReportLevels(o, m.levels, memory != nullptr, json);
  Json targets = Json::object();
  if (!m.baselines.empty()) {
    ReportBaselines(o, m.baselines, m.levels, bundle_path, threads, json,
                    targets);
  }
  ReportThroughputRatios(o, m.levels, throughput_median, targets);
  if (memory != nullptr) {
    ReportServerMemory(m.levels, memory->idle, memory->after, json, targets);
  }
  if (o.codec_sweep) json["codec_sweep"] = CodecSweep(w.content, 200);
  json["targets"] = std::move(targets);
  json["load_average_end"] = LoadAverage();
  std::printf("load average at the end: %s\n", LoadAverage().c_str());
  json["options"] = OptionsJson(o, threads);
  json["workload"] = WorkloadJson(o, w);
}

}  // namespace

absl::Status Run(const LoadGenOptions& o) {
  const int threads = o.threads > 0 ? o.threads : AvailableCpus();
  Json json;
  json["load_average_start"] = LoadAverage();
  json["cpus"] = AvailableCpus();

  // The server first: posix_spawn before this process has any threads.
  std::unique_ptr<testing::ServerProcess> server;
  std::string address = o.target;
  int port = 0;
  if (address.empty()) {
    ASSIGN_OR_RETURN(port, testing::FreeLoopbackPort());
    const int max_c =
        *std::max_element(o.concurrency.begin(), o.concurrency.end());
    ASSIGN_OR_RETURN(server, StartServer(o, threads, max_c, port));
    address = absl::StrCat("127.0.0.1:", port);
    json["server"] = Json{{"binary", o.server_binary},
                          {"args", server->args()},
                          {"pid", server->pid()},
                          {"log", server->log_path()}};
  } else {
    json["server"] = Json{{"target", address}};
  }
  at::set_num_threads(threads);

  if (server) RETURN_IF_ERROR(server->WaitListening(port, 120));
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::Channel> channel,
                   ConnectToServer(address));
  auto stub = v1::FaceTune::NewStub(channel);
  ASSIGN_OR_RETURN(v1::ModelInfo info,
                   WaitForModel(*stub, o.model, o.version, server.get(), 120));
  ASSIGN_OR_RETURN(const Workload w, MakeWorkload(o, info));
  RETURN_IF_ERROR(CheckOneCall(*stub, w, o.deadline_s));
  if (!o.streams.empty()) {
    PrintBanner(o, address, w, threads);
    absl::Status streamed = RunStreamLevels(o, *stub, w, json);
    json["options"] = OptionsJson(o, threads);
    json["workload"] = WorkloadJson(o, w);
    if (server) {
      stub.reset();
      channel.reset();
      json["server"]["exit_code"] = server->Stop();
    }
    if (!o.json_path.empty()) RETURN_IF_ERROR(WriteJson(o.json_path, json));
    return streamed;
  }

  BaselineModel baseline;
  if (o.model_baseline) {
    ASSIGN_OR_RETURN(baseline, LoadBaselineModel(o, info));
    json["architecture"] = ArchitectureJson(baseline.architecture);
  }
  PrintBanner(o, address, w, threads);

  ServerMemory memory;
  if (server) memory.idle = ReadProcMemory(server->pid());
  ASSIGN_OR_RETURN(
      const Measurements m,
      MeasureRounds(o, *stub, w, baseline.model.get(), server.get()));
  if (server) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    memory.after = ReadProcMemory(server->pid());
  }
  Report(o, m, w, baseline.bundle_path, threads, server ? &memory : nullptr,
         json);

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
  if (!o.json_path.empty()) RETURN_IF_ERROR(WriteJson(o.json_path, json));
  return CheckMinOk(o, m.levels);
}

}  // namespace facetune::bench
