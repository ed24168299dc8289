#include "bench/load_gen_loop.h"

#include <algorithm>
#include <thread>

#include "bench/latency_stats.h"
#include "bench/load_gen_workload.h"
#include "bench/proc_stats.h"

namespace facetune::bench {
namespace {

// What one client thread saw.
struct CallerResult {
  std::map<grpc::StatusCode, std::vector<double>> latencies_ms;
  int64_t response_bytes = 0;
};

// One client thread: back-to-back calls until `end`.
void CallInLoop(v1::FaceTune::Stub& stub, const v1::TransferRequest& request,
                double deadline_s, Clock::time_point warm_end,
                Clock::time_point end, CallerResult& mine) {
  while (true) {
    const auto t0 = Clock::now();
    if (t0 >= end) break;
    grpc::ClientContext ctx;
    SetDeadline(ctx, deadline_s);
    v1::TransferResponse resp;
    const grpc::Status s = stub.Transfer(&ctx, request, &resp);
    const auto t1 = Clock::now();
    if (t1 >= warm_end && t1 <= end) {
      mine.latencies_ms[s.error_code()].push_back(Ms(t1 - t0));
    }
    if (s.ok() && resp.meshes_size() > 0) {
      mine.response_bytes = static_cast<int64_t>(resp.meshes(0).draco().size());
    }
  }
}

}  // namespace

LevelResult RunLoad(v1::FaceTune::Stub& stub,
                    const v1::TransferRequest& request, const LoadOptions& o,
                    pid_t server_pid) {
  const auto start = Clock::now();
  const auto warm_end = start + Seconds(o.warmup_s);
  const auto end = warm_end + Seconds(o.duration_s);
  std::vector<CallerResult> per(o.concurrency);
  std::vector<std::thread> threads;
  for (int t = 0; t < o.concurrency; ++t) {
    threads.emplace_back([&, t] {
      CallInLoop(stub, request, o.deadline_s, warm_end, end, per[t]);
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
  for (CallerResult& p : per) {
    for (auto& [code, v] : p.latencies_ms) {
      auto& all = r.latencies_ms[code];
      all.insert(all.end(), v.begin(), v.end());
    }
    r.response_bytes = std::max(r.response_bytes, p.response_bytes);
  }
  return r;
}

}  // namespace facetune::bench
