#include "bench/load_gen_report.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/channel.h"
#include "tests/testing/test_data.h"

namespace facetune::bench {
namespace {

const std::vector<double>& OkLatencies(const LevelResult& r) {
  static const std::vector<double> kNone;
  auto it = r.latencies_ms.find(grpc::StatusCode::OK);
  return it == r.latencies_ms.end() ? kNone : it->second;
}

// One round of one level.
Json LevelRoundJson(const LevelResult& r, bool with_server) {
  Json jr{{"round", r.round},
          {"window_s", r.window_s},
          {"ok", r.ok()},
          {"throughput_per_s", r.throughput()},
          {"ok_latency", SummaryJson(Summarize(OkLatencies(r)))},
          {"request_bytes", r.request_bytes},
          {"response_mesh_bytes", r.response_bytes},
          {"client_cpu_ms_per_call",
           r.ok() > 0 ? Json(1000 * r.client_cpu_s / r.ok()) : Json()}};
  if (r.server_cpu_s >= 0 && r.ok() > 0) {
    jr["server_cpu_ms_per_call"] = 1000 * r.server_cpu_s / r.ok();
    jr["server_cpu_utilization"] = r.server_cpu_s / r.window_s;
  }
  if (with_server) {
    jr["server_rss_before_kb"] = r.idle_rss_kb;
    jr["server_rss_peak_kb"] = r.peak_rss_kb;
    jr["server_vmhwm_kb"] = r.hwm_kb;
  }
  return jr;
}

// The histogram of `count` samples as rows of #s (60 for all of them).
void PrintHistogram(const Json& histogram, int64_t count) {
  for (const Json& b : histogram) {
    const std::string le = b["le_ms"].is_string()
                               ? std::string("+Inf")
                               : F(b["le_ms"].get<double>(), 1);
    const int64_t n = b["count"].get<int64_t>();
    std::printf(
        "%31s <= %8s ms %7ld %s\n", "", le.c_str(), n,
        std::string(std::min<int64_t>(60, (n * 60 + count - 1) / count), '#')
            .c_str());
  }
}

// Concurrency `c`'s rows of the table (one per status code) and its JSON;
// its median throughput in `throughput_median`.
Json ReportLevel(int c, const std::vector<LevelResult>& levels,
                 bool print_histogram, bool with_server,
                 std::map<int, double>& throughput_median) {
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
    rounds.push_back(LevelRoundJson(r, with_server));
  }
  throughput_median[c] = Median(thr);
  Json codes = Json::object();
  if (pooled.empty()) pooled[grpc::StatusCode::OK];
  for (const auto& [code, v] : pooled) {
    const Summary s = Summarize(v);
    Json js = SummaryJson(s);
    js["histogram"] = Histogram(v);
    codes[client::StatusCodeName(code)] = std::move(js);
    const bool first = code == pooled.begin()->first;
    std::printf(
        "%-11s %-18s %7ld %8s %8s %8s %8s %8s %10s\n",
        first ? std::to_string(c).c_str() : "",
        client::StatusCodeName(code).c_str(), s.count, F(s.mean).c_str(),
        F(s.p50).c_str(), F(s.p90).c_str(), F(s.p99).c_str(), F(s.max).c_str(),
        code == grpc::StatusCode::OK ? F(throughput_median[c]).c_str() : "");
    if (print_histogram) PrintHistogram(Histogram(v), s.count);
  }
  return Json{{"concurrency", c},
              {"measured_s", window},
              {"throughput_per_s_median", throughput_median[c]},
              {"codes", std::move(codes)},
              {"rounds", std::move(rounds)}};
}

// Per-round ratios of the in-process baseline against concurrency 1.
struct RoundRatios {
  std::vector<double> overhead_p50, overhead_mean, draco_share, paired_p50,
      cpu_share, server_cpu_share, server_cpu_ms, client_cpu_ms, model_cpu_ms;
};

double MeanModelCpuMs(const BaselineResult& b) {
  double model_cpu = 0;
  for (double x : b.model_cpu_ms) model_cpu += x;
  return model_cpu / std::max<size_t>(1, b.model_cpu_ms.size());
}

// Round b's overheads against its concurrency-1 level `r` (m, d, e: b's
// model, decode and encode times), in `ratios` and `jr`.
void AddOverheads(const BaselineResult& b, const LevelResult& r,
                  const Summary& m, const Summary& d, const Summary& e,
                  RoundRatios& ratios, Json& jr) {
  const Summary l = Summarize(r.latencies_ms.at(grpc::StatusCode::OK));
  ratios.overhead_p50.push_back(l.p50 / m.p50 - 1);
  ratios.overhead_mean.push_back(l.mean / m.mean - 1);
  ratios.draco_share.push_back((d.p50 + e.p50) / m.p50);
  jr["grpc_c1_p50_ms"] = l.p50;
  jr["overhead_p50"] = ratios.overhead_p50.back();
  // CPU time per call (robust to other processes' load): server and
  // client, over the in-process model call's.
  const double model_cpu = MeanModelCpuMs(b);
  if (r.server_cpu_s >= 0 && model_cpu > 0) {
    const double server_ms = 1000 * r.server_cpu_s / r.ok();
    const double client_ms = 1000 * r.client_cpu_s / r.ok();
    ratios.cpu_share.push_back((server_ms + client_ms) / model_cpu - 1);
    ratios.server_cpu_share.push_back(server_ms / model_cpu - 1);
    ratios.server_cpu_ms.push_back(server_ms);
    ratios.client_cpu_ms.push_back(client_ms);
    ratios.model_cpu_ms.push_back(model_cpu);
    jr["model_cpu_ms_mean"] = model_cpu;
    jr["cpu_overhead"] = ratios.cpu_share.back();
  }
}

// One round of the baseline, with its ratios against the same round's
// concurrency-1 level.
Json BaselineRoundJson(const BaselineResult& b,
                       const std::vector<LevelResult>& levels,
                       RoundRatios& ratios) {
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
    ratios.paired_p50.push_back(g.p50 / m.p50 - 1);
    jr["overhead_p50_paired"] = ratios.paired_p50.back();
  }
  for (const LevelResult& r : levels) {
    if (r.round != b.round || r.concurrency != 1 || r.ok() == 0) continue;
    AddOverheads(b, r, m, d, e, ratios, jr);
  }
  return jr;
}

// Every round's samples of `field` in one vector.
std::vector<double> Pool(const std::vector<BaselineResult>& baselines,
                         std::vector<double> BaselineResult::*field) {
  std::vector<double> all;
  for (const BaselineResult& b : baselines) {
    all.insert(all.end(), (b.*field).begin(), (b.*field).end());
  }
  return all;
}

void PrintOverheads(const RoundRatios& ratios, Json& targets) {
  if (!ratios.overhead_p50.empty()) {
    const double share = Median(ratios.overhead_p50);
    std::printf(
        "gRPC + Draco over the model call at concurrency 1: %+.1f%% at p50 "
        "(%+.1f%% at the mean; Draco alone %.1f%%%s); median of %zu "
        "round(s); target <= 15%%: %s\n",
        100 * share, 100 * Median(ratios.overhead_mean),
        100 * Median(ratios.draco_share),
        ratios.paired_p50.empty()
            ? ""
            : absl::StrFormat("; paired calls: %+.1f%%",
                              100 * Median(ratios.paired_p50))
                  .c_str(),
        ratios.overhead_p50.size(), share <= 0.15 ? "met" : "MISSED");
    targets["overhead_c1_p50"] =
        Json{{"value", share}, {"target_max", 0.15}, {"met", share <= 0.15}};
    targets["overhead_c1_mean"] = Median(ratios.overhead_mean);
    targets["draco_share_c1"] = Median(ratios.draco_share);
    if (!ratios.paired_p50.empty()) {
      targets["overhead_c1_p50_paired"] = Median(ratios.paired_p50);
    }
  }
  if (!ratios.cpu_share.empty()) {
    std::printf(
        "CPU time per call at concurrency 1: server %.2f ms + client %.2f "
        "ms vs the in-process model call's %.2f ms: gRPC + Draco %+.1f%% "
        "(server side alone %+.1f%%); median of %zu round(s)\n",
        Median(ratios.server_cpu_ms), Median(ratios.client_cpu_ms),
        Median(ratios.model_cpu_ms), 100 * Median(ratios.cpu_share),
        100 * Median(ratios.server_cpu_share), ratios.cpu_share.size());
    targets["cpu_overhead_c1"] = Median(ratios.cpu_share);
    targets["server_cpu_overhead_c1"] = Median(ratios.server_cpu_share);
  }
}

}  // namespace

std::string F(double x, int digits) {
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

std::map<int, double> ReportLevels(const LoadGenOptions& o,
                                   const std::vector<LevelResult>& levels,
                                   bool with_server, Json& json) {
  Json jl = Json::array();
  std::printf(
      "\nTransfer over gRPC (latency in ms; throughput = OK calls / s)\n");
  std::printf("%-11s %-18s %7s %8s %8s %8s %8s %8s %10s\n", "concurrency",
              "code", "calls", "mean", "p50", "p90", "p99", "max",
              "throughput");
  std::map<int, double> throughput_median;
  for (int c : o.concurrency) {
    jl.push_back(ReportLevel(c, levels, o.print_histogram, with_server,
                             throughput_median));
  }
  json["levels"] = std::move(jl);
  if (o.concurrency.size() > 1) std::printf("(throughput: median of rounds)\n");
  return throughput_median;
}

void ReportBaselines(const LoadGenOptions& o,
                     const std::vector<BaselineResult>& baselines,
                     const std::vector<LevelResult>& levels,
                     const std::string& bundle_path, int threads, Json& json,
                     Json& targets) {
  RoundRatios ratios;
  Json jb = Json::array();
  for (const BaselineResult& b : baselines) {
    jb.push_back(BaselineRoundJson(b, levels, ratios));
  }
  const Summary m = Summarize(Pool(baselines, &BaselineResult::model_ms));
  const Summary d = Summarize(Pool(baselines, &BaselineResult::decode_ms));
  const Summary e = Summarize(Pool(baselines, &BaselineResult::encode_ms));
  const Summary g = Summarize(Pool(baselines, &BaselineResult::grpc_ms));
  json["in_process"] =
      Json{{"bundle", bundle_path},          {"threads", threads},
           {"model", SummaryJson(m)},        {"draco_decode", SummaryJson(d)},
           {"draco_encode", SummaryJson(e)}, {"grpc_paired", SummaryJson(g)},
           {"rounds", std::move(jb)}};
  std::printf("\nIn process (%s, %d threads; ms)%s\n", bundle_path.c_str(),
              threads,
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
  PrintOverheads(ratios, targets);
}

void ReportThroughputRatios(const LoadGenOptions& o,
                            const std::vector<LevelResult>& levels,
                            const std::map<int, double>& throughput_median,
                            Json& targets) {
  if (throughput_median.count(1) == 0 || throughput_median.size() <= 1) return;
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
        c == 8
            ? Json{{"value", ratio}, {"target_min", 1.7}, {"met", ratio >= 1.7}}
            : Json(ratio);
  }
}

void ReportServerMemory(const std::vector<LevelResult>& levels,
                        const ProcMemory& idle, const ProcMemory& after,
                        Json& json, Json& targets) {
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
      idle.rss_kb / 1024.0, peak / 1024.0, after.rss_kb / 1024.0, hwm / 1024.0,
      hwm >= 0 && hwm <= 500 * 1024 ? "met" : "MISSED");
  json["server_memory"] = Json{{"idle_rss_kb", idle.rss_kb},
                               {"peak_rss_kb", peak},
                               {"after_rss_kb", after.rss_kb},
                               {"vmhwm_kb", hwm}};
  targets["server_vmhwm_mib"] = Json{{"value", hwm / 1024.0},
                                     {"target_max", 500},
                                     {"met", hwm >= 0 && hwm <= 500 * 1024}};
}

Json OptionsJson(const LoadGenOptions& o, int threads) {
  // output_bits -1: unset, the server's default.
  return Json{{"threads", threads},
              {"workers", o.workers},
              {"concurrency", o.concurrency},
              {"duration_s", o.duration_s},
              {"warmup_s", o.warmup_s},
              {"rounds", o.rounds},
              {"input_bits", o.input_bits},
              {"output_bits", o.output_bits.value_or(-1)},
              {"compact", o.compact},
              {"deadline_s", o.deadline_s}};
}

Json WorkloadJson(const LoadGenOptions& o, const Workload& w) {
  const v1::ModelInfo& info = w.info;
  return Json{
      {"model", info.model().name()},
      {"version", info.model().version()},
      {"vertices", info.vertex_count()},
      {"content_size", info.content_size()},
      {"style_size", info.style_size()},
      {"content",
       o.content.empty() ? testing::IctDataDir() + "/neutral.obj" : o.content},
      {"style", w.style_label},
      {"request_bytes", w.request.ByteSizeLong()}};
}

}  // namespace facetune::bench
