// Process start-up: absl::Mutex without its debug-build deadlock detection.
//
// Debian's abseil (20220623) is built without NDEBUG, so every
// absl::Mutex::Lock, gRPC's included (grpc_core::Mutex is an absl::Mutex),
// runs the deadlock detector: a global lock and a graph lookup
// (absl::synchronization_internal::GraphCycles) on every acquisition: 1.6%
// of the load generator's CPU at concurrency 1, and it shows in
// facetune-server's gRPC threads (perf, docs/performance.md "Service").
// facetune-server, facetune and facetune-loadgen call this first thing in
// main(), before any thread starts; the tests keep the detector.
#ifndef FACETUNE_CORE_UTIL_MUTEX_MODE_H_
#define FACETUNE_CORE_UTIL_MUTEX_MODE_H_

#include "absl/synchronization/mutex.h"

namespace facetune {

inline void DisableMutexDeadlockDetection() {
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
}

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_MUTEX_MODE_H_
