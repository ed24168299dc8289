// `facetune batch RPC`: many jobs from a jobs file or an input directory or
// glob (client/batch.h), over a client made from the connection flags.
#include <unistd.h>

#include <iostream>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "client/batch.h"
#include "client/cli_commands.h"
#include "client/cli_connection.h"

namespace facetune::client::cli {
namespace {

struct BatchFlags {
  ConnectionFlags conn;
  BatchOptions batch;
  std::string rpc;
  float alpha = 1.0f;
  std::string progress = "auto";
  // Options whose presence the callback checks.
  CLI::Option* jobs = nullptr;
  CLI::Option* inputs = nullptr;
  CLI::Option* alpha_opt = nullptr;
};

// --progress: "auto" is a bar on a terminal (stderr), else lines.
ProgressStyle ProgressStyleFromFlag(const std::string& progress) {
  if (progress == "auto") {
    return isatty(STDERR_FILENO) ? ProgressStyle::kBar : ProgressStyle::kLines;
  }
  if (progress == "bar") return ProgressStyle::kBar;
  if (progress == "lines") return ProgressStyle::kLines;
  return ProgressStyle::kNone;
}

// The rpc positional and where the jobs come from and go to.
void AddJobSourceFlags(CLI::App* cmd, BatchFlags* f) {
  cmd->add_option("rpc", f->rpc, "transfer | neutralize | rig | encode")
      ->required()
      ->check(CLI::IsMember({"transfer", "neutralize", "rig", "encode"}));
  f->jobs = cmd->add_option(
      "--jobs", f->batch.jobs_file,
      "jobs file: .csv (header row) or .jsonl, see client/README.md");
  f->inputs = cmd->add_option(
      "--inputs", f->batch.inputs,
      "every mesh file in this directory, or matching this glob (quote it)");
  cmd->add_option("--out", f->batch.output_dir,
                  "output directory for --inputs");
  f->jobs->excludes(f->inputs);
  cmd->add_option("--format", f->batch.format,
                  "output extension for --inputs (default: the input's)")
      ->check(CLI::IsMember({"", "obj", "ply", "off", "stl", "drc"}));
}

// Concurrency, resume, the jobs' defaults and the progress style.
void AddRunFlags(CLI::App* cmd, BatchFlags* f) {
  BatchOptions& b = f->batch;
  cmd->add_option("-c,--concurrency", b.concurrency, "requests in flight")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_flag("--skip-existing", b.skip_existing,
                "skip jobs whose output exists (resume)");
  cmd->add_option("-e,--expression", b.defaults.expression,
                  "default expression (transfer)");
  cmd->add_option("--style-mesh", b.defaults.style_mesh,
                  "default style face (transfer)");
  f->alpha_opt =
      cmd->add_option("--alpha", f->alpha, "default intensity (transfer, rig)");
  cmd->add_option("--neutral-face", b.defaults.neutral_face,
                  "default neutral face (transfer, neutralize, rig)");
  cmd->add_option("--expressions", b.defaults.expressions,
                  "default classes (rig)")
      ->delimiter(',');
  cmd->add_option("--progress", f->progress,
                  "auto (a bar on a terminal, else lines) | bar | lines | "
                  "none")
      ->check(CLI::IsMember({"auto", "bar", "lines", "none"}))
      ->capture_default_str();
}

int RunBatchCommand(FaceTuneClient& client, BatchFlags* f) {
  if (f->jobs->count() == 0 && f->inputs->count() == 0) {
    std::cerr << "facetune batch: give --jobs FILE or --inputs DIR|GLOB\n";
    return kExitUsage;
  }
  if (f->inputs->count() > 0 && f->batch.output_dir.empty()) {
    std::cerr << "facetune batch: --inputs needs --out DIR\n";
    return kExitUsage;
  }
  auto rpc = ParseBatchRpc(f->rpc);
  if (!rpc.ok()) return Fail("batch", rpc.status());
  BatchOptions& batch = f->batch;
  batch.rpc = *rpc;
  batch.model = f->conn.model;
  batch.output_options = f->conn.output;
  if (f->alpha_opt->count() > 0) batch.defaults.alpha = f->alpha;
  batch.progress = ProgressStyleFromFlag(f->progress);
  auto summary = RunBatch(client, batch, std::cerr);
  if (!summary.ok()) return Fail("batch", summary.status());
  PrintBatchSummary(*summary, std::cout);
  return summary->failed > 0 ? kExitFailure : kExitOk;
}

}  // namespace

void AddBatchCommand(CLI::App& app, int* exit_code) {
  auto f = std::make_shared<BatchFlags>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Many jobs (transfer, neutralize, rig or encode) from a jobs file or "
      "an input directory/glob, concurrently, with retries; exits 1 when any "
      "job failed");
  AddConnectionFlags(cmd, &f->conn);
  AddModelFlags(cmd, &f->conn, /*with_bits=*/true);
  AddJobSourceFlags(cmd, f.get());
  AddRunFlags(cmd, f.get());
  cmd->callback([f, exit_code] {
    *exit_code = RunWithClient("batch", &f->conn, [&](FaceTuneClient& client) {
      return RunBatchCommand(client, f.get());
    });
  });
}

}  // namespace facetune::client::cli
