// The job list of `facetune batch RPC` (client/batch.h runs it): which RPC,
// one BatchJob per job, and the two ways to get them. Formats:
// client/README.md.
//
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
//    --inputs GLOB (glob(3) matches, sorted; client/glob.h) with --out DIR:
//    the output of input a/b.ply is DIR/b.<format> (default: the input's
//    extension), DIR/b/ for rig, DIR/b.json for encode.
// A job's empty fields take BatchJobDefaults (the command-line flags); its
// style is its own expression or style_mesh when it has either, else the
// defaults'.
#ifndef FACETUNE_CLIENT_BATCH_SPEC_H_
#define FACETUNE_CLIENT_BATCH_SPEC_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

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

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_BATCH_SPEC_H_
