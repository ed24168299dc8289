// `facetune batch RPC`: many single-face jobs (transfer, neutralize, rig or
// encode), `concurrency` calls in flight over one FaceTuneClient (whose
// deadline and retries apply to every call), with progress, resume and a
// summary. Formats: client/README.md.
//
// Jobs come from a jobs file or from inputs:
//  * CSV (.csv): a header row naming the columns, then one job per line.
//    Columns: input (required), output (required), expression, style_mesh,
//    style_neutral (with style_mesh: the same person's neutral, to transfer
//    the change between them), alpha, neutral_face, expressions (rig;
//    separated by ';' or, quoted, by
//    ','). Fields may be double-quoted ("" is a quote); one job per line.
//  * JSONL (.jsonl, .ndjson): one JSON object per line with the same keys;
//    "alpha" a number, "expressions" an array of strings.
//  In both, blank lines and lines starting with '#' are skipped, unknown
//  columns or keys are errors, and relative paths are relative to the jobs
//  file's directory.
//  * --inputs DIR (every .obj .ply .off .stl .drc file in it, sorted) or
//    --inputs GLOB (glob(3) matches, sorted) with --out DIR: the output of
//    input a/b.ply is DIR/b.<format> (default: the input's extension),
//    DIR/b/ for rig, DIR/b.json for encode.
// A job's empty fields take BatchJobDefaults (the command-line flags); its
// style is its own expression or style_mesh when it has either, else the
// defaults'.
//
// Outputs: transfer and neutralize write a mesh file, encode a codes file
// (client/commands.h), rig a directory ending with rig.json. Files are
// written atomically, so an existing output is complete: skip_existing skips
// a job whose output file (rig: <dir>/rig.json) exists.
//
// Progress goes to the given stream: kBar redraws one line with a bar,
// counts, rate and ETA (for a terminal) and prints failures above it; kLines
// prints one line per finished job. A failed job does not stop the others;
// the summary lists every failure.
#ifndef FACETUNE_CLIENT_BATCH_H_
#define FACETUNE_CLIENT_BATCH_H_

#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/commands.h"
#include "client/rpc_client.h"

namespace facetune::client {

enum class BatchRpc { kTransfer, kNeutralize, kRig, kEncode };

// "transfer", "neutralize", "rig", "encode".
absl::StatusOr<BatchRpc> ParseBatchRpc(const std::string& name);
const char* BatchRpcName(BatchRpc rpc);

struct BatchJob {
  // Where the job came from, for messages: "jobs.csv:3" or the input path.
  std::string origin;
  std::string input;
  std::string output;
  std::string expression;
  std::string style_mesh;
  // With style_mesh: that person's neutral face (Style.change; transfer
  // --style-neutral).
  std::string style_neutral;
  std::optional<float> alpha;
  std::string neutral_face;
  std::vector<std::string> expressions;
};

struct BatchJobDefaults {
  std::string expression;
  std::string style_mesh;
  std::optional<float> alpha;
  std::string neutral_face;
  std::vector<std::string> expressions;
};

// Parses a .csv or .jsonl jobs file. InvalidArgument names the file and line.
absl::StatusOr<std::vector<BatchJob>> ReadJobsFile(const std::string& path);

// Jobs for every input of a directory or glob (see above). NotFound when
// nothing matches.
absl::StatusOr<std::vector<BatchJob>> JobsFromInputs(
    const std::string& dir_or_glob, const std::string& output_dir, BatchRpc rpc,
    const std::string& format);

enum class ProgressStyle { kNone, kLines, kBar };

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
