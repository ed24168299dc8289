// Default worker and libtorch intra-op thread counts of facetune-server
// (--workers, --threads; server/README.md). Header-only: main() and
// tests/server/thread_defaults_test.cc use it.
#ifndef FACETUNE_SERVER_THREAD_DEFAULTS_H_
#define FACETUNE_SERVER_THREAD_DEFAULTS_H_

#include <algorithm>

namespace facetune::server {

struct ThreadCounts {
  int workers = 1;  // threads running admitted calls
  int threads = 1;  // libtorch intra-op threads (at::set_num_threads)
};

// `cpus`: the CPUs this process may use (the affinity mask; values < 1 count
// as 1). `workers_flag`, `threads_flag`: --workers and --threads, 0 = default.
// Workers default to the CPUs; intra-op threads to the CPUs each worker gets,
// max(1, cpus / workers), so workers x threads does not exceed the CPUs
// (1 thread when workers = CPUs): concurrent calls, not intra-op threads,
// use the cores. Values given explicitly are kept as they are.
inline ThreadCounts ResolveThreadCounts(int cpus, int workers_flag,
                                        int threads_flag) {
  cpus = std::max(cpus, 1);
  ThreadCounts c;
  c.workers = workers_flag > 0 ? workers_flag : cpus;
  c.threads = threads_flag > 0 ? threads_flag : std::max(1, cpus / c.workers);
  return c;
}

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_THREAD_DEFAULTS_H_
