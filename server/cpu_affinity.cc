#include "server/cpu_affinity.h"

#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace facetune::server {

absl::StatusOr<PinWorkers> ParsePinWorkers(absl::string_view text) {
  if (text == "auto") return PinWorkers::kAuto;
  if (text == "on") return PinWorkers::kOn;
  if (text == "off") return PinWorkers::kOff;
  return absl::InvalidArgumentError(absl::StrCat(
      "--pin-workers: expected auto, on or off, got '", text, "'"));
}

std::vector<int> AffinityCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(cpu, &set)) cpus.push_back(cpu);
  }
  return cpus;
}

std::vector<int> WorkerCpus(PinWorkers mode, int worker, int workers,
                            int threads, const std::vector<int>& cpus) {
  const int n = static_cast<int>(cpus.size());
  if (mode == PinWorkers::kOff || n == 0 || worker < 0 || workers < 1 ||
      threads < 1) {
    return {};
  }
  if (mode == PinWorkers::kAuto &&
      static_cast<long long>(workers) * threads != n) {
    return {};
  }
  std::vector<int> mine;
  const int take = threads < n ? threads : n;
  for (int k = 0; k < take; ++k) {
    mine.push_back(cpus[(static_cast<long long>(worker) * threads + k) % n]);
  }
  return mine;
}

absl::Status PinCurrentThread(const std::vector<int>& cpus) {
  if (cpus.empty()) {
    return absl::InvalidArgumentError("PinCurrentThread: no CPUs");
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int cpu : cpus) {
    if (cpu < 0 || cpu >= CPU_SETSIZE) {
      return absl::InvalidArgumentError(
          absl::StrCat("PinCurrentThread: CPU ", cpu, " is out of range"));
    }
    CPU_SET(cpu, &set);
  }
  const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  if (err != 0) {
    return absl::FailedPreconditionError(
        absl::StrCat("cannot pin a thread to CPU(s) ", absl::StrJoin(cpus, ","),
                     ": ", std::strerror(err)));
  }
  return absl::OkStatus();
}

}  // namespace facetune::server
