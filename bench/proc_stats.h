// What facetune-loadgen reads about processes from /proc: resident memory
// (sampled on a thread while the load runs), CPU time, the CPUs this process
// may run on, the load average.
#ifndef FACETUNE_BENCH_PROC_STATS_H_
#define FACETUNE_BENCH_PROC_STATS_H_

#include <sys/types.h>

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "bench/latency_stats.h"

namespace facetune::bench {

// The CPUs in this process's affinity mask (at least 1).
int AvailableCpus();

// /proc/loadavg's 1, 5 and 15 minute figures, space separated.
std::string LoadAverage();

struct ProcMemory {
  int64_t rss_kb = -1;  // VmRSS
  int64_t hwm_kb = -1;  // VmHWM (peak RSS over the process's life)
};

// From /proc/PID/status; -1 for what cannot be read.
ProcMemory ReadProcMemory(pid_t pid);

// CPU seconds (user + system, every thread) a process has used so far, from
// /proc/PID/stat (clock-tick resolution); -1 if unreadable.
double ProcessCpuSeconds(pid_t pid);

// CPU seconds this process has used so far (every thread).
double SelfCpuSeconds();

// Samples VmRSS of a process on its own thread while alive; keeps the peak.
class RssSampler {
 public:
  RssSampler(pid_t pid, double interval_s)
      : pid_(pid),
        interval_(Seconds(interval_s)),
        thread_([this] { Loop(); }) {}
  ~RssSampler() { Stop(); }
  RssSampler(const RssSampler&) = delete;
  RssSampler& operator=(const RssSampler&) = delete;

  // Stops sampling; returns the peak VmRSS seen (kB, -1 if none).
  int64_t Stop();

 private:
  void Loop();

  const pid_t pid_;
  const Clock::duration interval_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  int64_t peak_kb_ = -1;
  std::thread thread_;
};

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_PROC_STATS_H_
