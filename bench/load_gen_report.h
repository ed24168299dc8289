// facetune-loadgen's report: the tables on stdout and the same figures in
// the JSON report. Ratios (overhead over the model call, throughput of N
// over 1) are computed within each round, and their median over rounds is
// reported.
#ifndef FACETUNE_BENCH_LOAD_GEN_REPORT_H_
#define FACETUNE_BENCH_LOAD_GEN_REPORT_H_

#include <map>
#include <string>
#include <vector>

#include "bench/latency_stats.h"
#include "bench/load_gen_baseline.h"
#include "bench/load_gen_loop.h"
#include "bench/load_gen_options.h"
#include "bench/load_gen_workload.h"
#include "bench/proc_stats.h"
#include "core/model/bundle.h"

namespace facetune::bench {

// `x` with `digits` decimals; "-" for NaN.
std::string F(double x, int digits = 2);

Json ArchitectureJson(const BundleArchitecture& a);

// The Transfer over gRPC table (every status code's latencies pooled over
// the rounds, the median throughput; with o.print_histogram the histograms
// too) and json["levels"]. `with_server`: the levels carry the started
// server's memory. Returns the median throughput of each level.
std::map<int, double> ReportLevels(const LoadGenOptions& o,
                                   const std::vector<LevelResult>& levels,
                                   bool with_server, Json& json);

// The in-process table, json["in_process"], and the overhead of gRPC +
// Draco over the model call at concurrency 1, in time and in CPU time, in
// `targets`.
void ReportBaselines(const LoadGenOptions& o,
                     const std::vector<BaselineResult>& baselines,
                     const std::vector<LevelResult>& levels,
                     const std::string& bundle_path, int threads, Json& json,
                     Json& targets);

// Throughput of each level over concurrency 1's, per round, when both were
// run (`throughput_median` from ReportLevels).
void ReportThroughputRatios(const LoadGenOptions& o,
                            const std::vector<LevelResult>& levels,
                            const std::map<int, double>& throughput_median,
                            Json& targets);

// The started server's VmRSS before, during and after the load, and VmHWM.
void ReportServerMemory(const std::vector<LevelResult>& levels,
                        const ProcMemory& idle, const ProcMemory& after,
                        Json& json, Json& targets);

Json OptionsJson(const LoadGenOptions& o, int threads);

Json WorkloadJson(const LoadGenOptions& o, const Workload& w);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_REPORT_H_
