#include "client/batch.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The file whose existence marks the job done.
std::string DoneMarker(BatchRpc rpc, const BatchJob& job) {
  if (rpc == BatchRpc::kRig) {
    return (fs::path(job.output) / kRigManifest).string();
  }
  return job.output;
}

absl::Status MakeParent(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return absl::OkStatus();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) {
    return absl::PermissionDeniedError(absl::StrCat(
        "cannot create directory ", parent.string(), ": ", ec.message()));
  }
  return absl::OkStatus();
}

absl::Status RunJob(FaceTuneClient& client, const BatchOptions& options,
                    const BatchJob& job) {
  const BatchJobDefaults& d = options.defaults;
  NeutralSelection neutral;
  neutral.face = job.neutral_face.empty() ? d.neutral_face : job.neutral_face;
  const std::optional<float> alpha =
      job.alpha.has_value() ? job.alpha : d.alpha;
  switch (options.rpc) {
    case BatchRpc::kTransfer: {
      RETURN_IF_ERROR(MakeParent(job.output));
      TransferCommand c;
      c.model = options.model;
      c.input = job.input;
      c.output = job.output;
      if (!job.expression.empty() || !job.style_mesh.empty()) {
        c.expression = job.expression;
        c.style_mesh = job.style_mesh;
        c.style_neutral = job.style_neutral;
      } else {
        c.expression = d.expression;
        c.style_mesh = d.style_mesh;
      }
      c.alpha = alpha;
      c.neutral = neutral;
      c.output_options = options.output_options;
      return RunTransfer(client, c);
    }
    case BatchRpc::kNeutralize: {
      RETURN_IF_ERROR(MakeParent(job.output));
      NeutralizeCommand c;
      c.model = options.model;
      c.input = job.input;
      c.output = job.output;
      c.neutral = neutral;
      c.output_options = options.output_options;
      return RunNeutralize(client, c);
    }
    case BatchRpc::kRig: {
      RigCommand c;
      c.model = options.model;
      c.input = job.input;
      c.output_dir = job.output;
      c.expressions = job.expressions.empty() ? d.expressions : job.expressions;
      c.alpha = alpha;
      c.neutral = neutral;
      c.format = options.format.empty() ? "obj" : options.format;
      c.output_options = options.output_options;
      return RunRig(client, c);
    }
    case BatchRpc::kEncode: {
      RETURN_IF_ERROR(MakeParent(job.output));
      EncodeCommand c;
      c.model = options.model;
      c.inputs = {job.input};
      c.output = job.output;
      std::ostringstream unused;
      return RunEncode(client, c, unused);
    }
  }
  return absl::InternalError("unknown batch rpc");
}

// Every job before any call: no output twice, and each transfer job with
// exactly one style (style_neutral only with its own style_mesh).
absl::Status ValidateJobs(const BatchOptions& options,
                          const std::vector<BatchJob>& jobs) {
  std::map<std::string, std::string> outputs;  // normalized output -> origin
  for (const BatchJob& job : jobs) {
    const std::string key =
        fs::absolute(job.output).lexically_normal().string();
    auto [it, inserted] = outputs.emplace(key, job.origin);
    if (!inserted) {
      return absl::InvalidArgumentError(
          absl::StrCat(job.origin, ": output ", job.output,
                       " is also the output of ", it->second));
    }
    if (options.rpc == BatchRpc::kTransfer) {
      const bool own = !job.expression.empty() || !job.style_mesh.empty();
      const int sources =
          own ? !job.expression.empty() + !job.style_mesh.empty()
              : !options.defaults.expression.empty() +
                    !options.defaults.style_mesh.empty();
      if (sources != 1) {
        return absl::InvalidArgumentError(absl::StrCat(
            job.origin,
            ": a transfer job needs exactly one of expression and style_mesh "
            "(in the job, or --expression / --style-mesh)"));
      }
      if (!job.style_neutral.empty() && job.style_mesh.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(
            job.origin,
            ": style_neutral (the style face's own neutral) needs the job's "
            "style_mesh"));
      }
    }
  }
  return absl::OkStatus();
}

// Which jobs skip_existing skips: those whose done marker exists.
std::vector<bool> JobsToSkip(const BatchOptions& options,
                             const std::vector<BatchJob>& jobs) {
  std::vector<bool> skip(jobs.size(), false);
  for (size_t i = 0; i < jobs.size(); ++i) {
    std::error_code ec;
    skip[i] = options.skip_existing &&
              fs::exists(DoneMarker(options.rpc, jobs[i]), ec);
  }
  return skip;
}

// Runs every job not skipped on min(concurrency, jobs) threads, reporting
// each as it finishes; returns each job's status (OK when skipped).
std::vector<absl::Status> RunJobsConcurrently(FaceTuneClient& client,
                                              const BatchOptions& options,
                                              const std::vector<BatchJob>& jobs,
                                              const std::vector<bool>& skip,
                                              BatchProgress& report) {
  std::vector<absl::Status> results(jobs.size());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (;;) {
      const size_t i = next.fetch_add(1);
      if (i >= jobs.size()) return;
      if (skip[i]) continue;
      const auto t0 = Clock::now();
      results[i] = RunJob(client, options, jobs[i]);
      const double seconds =
          std::chrono::duration<double>(Clock::now() - t0).count();
      report.Done(jobs[i],
                  results[i].ok() ? BatchProgress::Outcome::kOk
                                  : BatchProgress::Outcome::kFailed,
                  results[i], seconds);
    }
  };
  const int threads =
      std::max(1, std::min(options.concurrency, static_cast<int>(jobs.size())));
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  return results;
}

// The counts and failures of `summary`, in job order.
void Tally(const std::vector<BatchJob>& jobs, const std::vector<bool>& skip,
           const std::vector<absl::Status>& results, BatchSummary* summary) {
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (skip[i]) {
      ++summary->skipped;
    } else if (results[i].ok()) {
      ++summary->ok;
    } else {
      ++summary->failed;
      summary->failures.push_back({jobs[i].origin, jobs[i].input, results[i]});
    }
  }
}

}  // namespace

absl::StatusOr<BatchSummary> RunBatchJobs(FaceTuneClient& client,
                                          const BatchOptions& options,
                                          std::vector<BatchJob> jobs,
                                          std::ostream& progress) {
  RETURN_IF_ERROR(ValidateJobs(options, jobs));
  BatchSummary summary;
  summary.rpc = options.rpc;
  summary.total = static_cast<int>(jobs.size());
  const auto start = Clock::now();
  const int64_t retries_before = client.retries();

  BatchProgress report(options.progress, summary.total, options.bar_width,
                       progress);
  const std::vector<bool> skip = JobsToSkip(options, jobs);
  if (std::find(skip.begin(), skip.end(), false) != skip.end()) {
    // Fetch the template once, up front: an unreachable server or an unknown
    // model fails the batch here instead of every job.
    v1::ModelRef ref;
    ref.set_name(options.model.name);
    ref.set_version(options.model.version);
    RETURN_IF_ERROR(client.Template(ref).status());
  }
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (skip[i]) {
      report.Done(jobs[i], BatchProgress::Outcome::kSkipped, absl::OkStatus(),
                  0);
    }
  }
  const std::vector<absl::Status> results =
      RunJobsConcurrently(client, options, jobs, skip, report);
  report.Finish();

  Tally(jobs, skip, results, &summary);
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  summary.retries = client.retries() - retries_before;
  return summary;
}

absl::StatusOr<BatchSummary> RunBatch(FaceTuneClient& client,
                                      const BatchOptions& options,
                                      std::ostream& progress) {
  if (options.jobs_file.empty() == options.inputs.empty()) {
    return absl::InvalidArgumentError("give a jobs file or inputs, not both");
  }
  std::vector<BatchJob> jobs;
  if (!options.jobs_file.empty()) {
    ASSIGN_OR_RETURN(jobs, ReadJobsFile(options.jobs_file));
  } else {
    if (options.output_dir.empty()) {
      return absl::InvalidArgumentError("inputs need an output directory");
    }
    ASSIGN_OR_RETURN(jobs, JobsFromInputs(options.inputs, options.output_dir,
                                          options.rpc, options.format));
  }
  if (jobs.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(options.jobs_file, ": no jobs"));
  }
  return RunBatchJobs(client, options, std::move(jobs), progress);
}

void PrintBatchSummary(const BatchSummary& summary, std::ostream& out) {
  const int processed = summary.ok + summary.failed;
  char line[256];
  std::snprintf(line, sizeof(line),
                "batch %s: %d jobs: %d ok, %d failed, %d skipped in %.2f s "
                "(%.2f jobs/s, %lld retries)",
                BatchRpcName(summary.rpc), summary.total, summary.ok,
                summary.failed, summary.skipped, summary.seconds,
                summary.seconds > 0 ? processed / summary.seconds : 0.0,
                static_cast<long long>(summary.retries));
  out << line << "\n";
  for (const BatchFailure& f : summary.failures) {
    out << "FAILED " << f.origin << " (" << f.input
        << "): " << absl::StatusCodeToString(f.status.code()) << ": "
        << f.status.message() << "\n";
  }
}

}  // namespace facetune::client
