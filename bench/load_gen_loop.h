// facetune-loadgen's closed loop: N client threads on one channel, each
// with one outstanding Transfer at a time, for a warm-up (discarded) and a
// measured window.
#ifndef FACETUNE_BENCH_LOAD_GEN_LOOP_H_
#define FACETUNE_BENCH_LOAD_GEN_LOOP_H_

#include <grpcpp/grpcpp.h>
#include <sys/types.h>

#include <cstdint>
#include <map>
#include <vector>

#include "facetune/v1/facetune.grpc.pb.h"

namespace facetune::bench {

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
// [warm-up end, end] are recorded; none is started after the end. With
// `server_pid` > 0, that process's CPU time over the window is measured.
LevelResult RunLoad(v1::FaceTune::Stub& stub,
                    const v1::TransferRequest& request, const LoadOptions& o,
                    pid_t server_pid);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_LOOP_H_
