// Pinning facetune-server's workers to CPUs (--pin-workers,
// server/README.md).
//
// A worker that the scheduler moves between CPUs, or whose CPU the
// gRPC and client threads also use between its calls, runs the model
// slower: on the 2-CPU benchmark machine a Transfer took 4.65 ms in an
// unpinned worker against 3.7 ms in a pinned one, and the c=1 p50 over
// gRPC was 5.85 ms unpinned against 4.35 ms pinned (docs/performance.md
// "Service"). Pinning is right only when the process owns its CPUs (a taskset
// or cpuset, or Kubernetes' static CPU manager policy, which gives a Guaranteed
// pod exclusive CPUs); on a CPU pool shared with other processes it is not,
// which is why `kAuto` pins only when the workers' threads fill the mask
// exactly.
//
// Free functions, thread-safe (they read or set the calling thread's
// affinity only).
#ifndef FACETUNE_SERVER_CPU_AFFINITY_H_
#define FACETUNE_SERVER_CPU_AFFINITY_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace facetune::server {

enum class PinWorkers {
  kAuto,  // pin when workers x threads == the CPUs in the affinity mask
  kOn,    // always pin (blocks of CPUs reused round robin when too few)
  kOff,   // never pin: the kernel places every thread
};

// "auto", "on", "off" -> PinWorkers; anything else: InvalidArgument.
absl::StatusOr<PinWorkers> ParsePinWorkers(absl::string_view text);

// The CPUs in the calling thread's affinity mask, ascending; empty when the
// mask cannot be read.
std::vector<int> AffinityCpus();

// The CPUs worker `worker` (0-based, of `workers`) is pinned to, each
// worker running `threads` intra-op threads: the `threads` CPUs of
// `cpus` starting at worker * threads (wrapping around), or empty = leave it
// unpinned (kOff; kAuto unless workers * threads == cpus.size(); no CPUs).
std::vector<int> WorkerCpus(PinWorkers mode, int worker, int workers,
                            int threads, const std::vector<int>& cpus);

// Restricts the calling thread to `cpus` (threads it starts later inherit
// this, e.g. OpenMP's). Errors: InvalidArgument for an empty list or a
// negative CPU, and the kernel's refusal (a CPU outside the process's
// cpuset or offline) as FailedPrecondition with the CPUs named.
absl::Status PinCurrentThread(const std::vector<int>& cpus);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_CPU_AFFINITY_H_
