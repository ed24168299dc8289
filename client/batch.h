// `facetune batch RPC`: many single-face jobs (transfer, neutralize, rig or
// encode), `concurrency` calls in flight over one FaceTuneClient (whose
// deadline and retries apply to every call), with progress, resume and a
// summary. Formats: client/README.md. The job list (jobs files, --inputs)
// and the defaults a job's empty fields take: client/batch_spec.h; the
// progress lines and bar: client/progress.h.
//
// Outputs: transfer and neutralize write a mesh file, encode a codes file
// (client/commands.h), rig a directory ending with rig.json. Files are
// written atomically, so an existing output is complete: skip_existing skips
// a job whose output file (rig: <dir>/rig.json) exists.
//
// A failed job does not stop the others; the summary lists every failure.
#ifndef FACETUNE_CLIENT_BATCH_H_
#define FACETUNE_CLIENT_BATCH_H_

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/batch_spec.h"
#include "client/commands.h"
#include "client/progress.h"
#include "client/rpc_client.h"

namespace facetune::client {

struct BatchOptions {
  BatchRpc rpc = BatchRpc::kTransfer;
  // Exactly one source: a jobs file, or inputs (directory or glob) with
  // output_dir.
  std::string jobs_file;
  std::string inputs;
  std::string output_dir;
  std::string format;  // output extension for `inputs`; "": the input's
  ModelSelection model;
  OutputSelection output_options;
  BatchJobDefaults defaults;
  int concurrency = 4;  // calls in flight, >= 1
  bool skip_existing = false;
  ProgressStyle progress = ProgressStyle::kLines;
  int bar_width = 30;  // characters of the progress bar
};

struct BatchFailure {
  std::string origin;  // BatchJob::origin
  std::string input;
  absl::Status status;
};

struct BatchSummary {
  BatchRpc rpc = BatchRpc::kTransfer;
  int total = 0;
  int ok = 0;
  int failed = 0;
  int skipped = 0;
  double seconds = 0;                  // wall time of the whole batch
  int64_t retries = 0;                 // call retries made during the batch
  std::vector<BatchFailure> failures;  // in job order
};

// Runs `jobs`. Fails as a whole (before any job runs) only for invalid jobs
// (a transfer job without exactly one style, duplicate outputs) or when the
// model's template cannot be fetched; per-job errors are in the summary.
absl::StatusOr<BatchSummary> RunBatchJobs(FaceTuneClient& client,
                                          const BatchOptions& options,
                                          std::vector<BatchJob> jobs,
                                          std::ostream& progress);

// Reads the jobs (jobs_file or inputs) and runs them.
absl::StatusOr<BatchSummary> RunBatch(FaceTuneClient& client,
                                      const BatchOptions& options,
                                      std::ostream& progress);

// "batch transfer: 10 jobs: 8 ok, 1 failed, 1 skipped in 2.1 s (4.3 jobs/s,
// 0 retries)" then one "FAILED origin (input): CODE: message" per failure.
void PrintBatchSummary(const BatchSummary& summary, std::ostream& out);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_BATCH_H_
