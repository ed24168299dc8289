// One facetune-loadgen run: start or reach the server, build the workload,
// measure every round (the in-process baseline, then each concurrency
// level, one after the other so that they never compete for the CPUs),
// report, stop the server.
#ifndef FACETUNE_BENCH_LOAD_GEN_RUN_H_
#define FACETUNE_BENCH_LOAD_GEN_RUN_H_

#include "absl/status/status.h"
#include "bench/load_gen_options.h"

namespace facetune::bench {

// FailedPrecondition when a level got fewer than o.min_ok OK calls (after
// the report is written); other errors for a setup that failed.
absl::Status Run(const LoadGenOptions& o);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_RUN_H_
