#include "client/batch.h"

#include <glob.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "nlohmann/json.hpp"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* const kColumns[] = {"input",       "output",       "expression",
                                "style_mesh",  "alpha",        "neutral_face",
                                "expressions", "style_neutral"};

bool IsKnownColumn(const std::string& name) {
  return std::find(std::begin(kColumns), std::end(kColumns), name) !=
         std::end(kColumns);
}

// Splits one CSV line: fields separated by ',', optionally double-quoted
// with "" for a quote.
absl::StatusOr<std::vector<std::string>> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, was_quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          field.push_back('"');
          ++i;
        } else {
          quoted = false;
        }
      } else {
        field.push_back(c);
      }
    } else if (c == '"' && absl::StripAsciiWhitespace(field).empty()) {
      quoted = was_quoted = true;
      field.clear();
    } else if (c == ',') {
      fields.push_back(
          was_quoted ? field : std::string(absl::StripAsciiWhitespace(field)));
      field.clear();
      was_quoted = false;
    } else {
      field.push_back(c);
    }
  }
  if (quoted) return absl::InvalidArgumentError("unterminated quote");
  fields.push_back(was_quoted ? field
                              : std::string(absl::StripAsciiWhitespace(field)));
  return fields;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  for (absl::string_view part : absl::StrSplit(text, absl::ByAnyChar(",;"))) {
    part = absl::StripAsciiWhitespace(part);
    if (!part.empty()) out.emplace_back(part);
  }
  return out;
}

std::string Resolve(const fs::path& base, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute()) return path;
  return (base / path).lexically_normal().string();
}

// Sets `key` of `job` from text (CSV) .
absl::Status SetField(BatchJob* job, const std::string& key,
                      const std::string& value) {
  if (key == "input") {
    job->input = value;
  } else if (key == "output") {
    job->output = value;
  } else if (key == "expression") {
    job->expression = value;
  } else if (key == "style_mesh") {
    job->style_mesh = value;
  } else if (key == "style_neutral") {
    job->style_neutral = value;
  } else if (key == "neutral_face") {
    job->neutral_face = value;
  } else if (key == "expressions") {
    job->expressions = SplitList(value);
  } else if (key == "alpha") {
    if (value.empty()) return absl::OkStatus();
    float alpha = 0;
    if (!absl::SimpleAtof(value, &alpha) || !std::isfinite(alpha)) {
      return absl::InvalidArgumentError(
          absl::StrCat("alpha '", value, "' is not a finite number"));
    }
    job->alpha = alpha;
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown column '", key, "'"));
  }
  return absl::OkStatus();
}

absl::Status SetJsonField(BatchJob* job, const std::string& key,
                          const json& value) {
  if (!IsKnownColumn(key)) {
    return absl::InvalidArgumentError(absl::StrCat("unknown key '", key, "'"));
  }
  if (key == "alpha") {
    if (!value.is_number() || !std::isfinite(value.get<double>())) {
      return absl::InvalidArgumentError("\"alpha\" must be a finite number");
    }
    job->alpha = value.get<float>();
    return absl::OkStatus();
  }
  if (key == "expressions" && value.is_array()) {
    for (const json& e : value) {
      if (!e.is_string()) {
        return absl::InvalidArgumentError("\"expressions\" must hold strings");
      }
      job->expressions.push_back(e.get<std::string>());
    }
    return absl::OkStatus();
  }
  if (!value.is_string()) {
    return absl::InvalidArgumentError(
        absl::StrCat("\"", key, "\" must be a string"));
  }
  return SetField(job, key, value.get<std::string>());
}

bool IsMeshFile(const fs::path& path) {
  return MeshFormatFromPath(path.string()).ok();
}

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld:%02lld",
                  static_cast<long long>(s / 3600),
                  static_cast<long long>(s / 60 % 60),
                  static_cast<long long>(s % 60));
  } else {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld",
                  static_cast<long long>(s / 60),
                  static_cast<long long>(s % 60));
  }
  return buf;
}

// Thread-safe progress reporting.
class Progress {
 public:
  Progress(ProgressStyle style, int total, int bar_width, std::ostream& out)
      : style_(style),
        total_(total),
        bar_width_(std::max(bar_width, 5)),
        out_(out),
        start_(Clock::now()) {}

  enum class Outcome { kOk, kFailed, kSkipped };

  void Done(const BatchJob& job, Outcome outcome, const absl::Status& status,
            double seconds) {
    absl::MutexLock lock(&mu_);
    switch (outcome) {
      case Outcome::kOk:
        ++ok_;
        break;
      case Outcome::kFailed:
        ++failed_;
        break;
      case Outcome::kSkipped:
        ++skipped_;
        break;
    }
    const int done = ok_ + failed_ + skipped_;
    if (style_ == ProgressStyle::kLines) {
      out_ << "[" << done << "/" << total_ << "] ";
      if (outcome == Outcome::kOk) {
        char ms[32];
        std::snprintf(ms, sizeof(ms), "%.0f ms", seconds * 1e3);
        out_ << "ok " << job.input << " -> " << job.output << " (" << ms
             << ")\n";
      } else if (outcome == Outcome::kSkipped) {
        out_ << "skipped " << job.input << " (" << job.output << " exists)\n";
      } else {
        out_ << "FAILED " << job.origin << " (" << job.input
             << "): " << absl::StatusCodeToString(status.code()) << ": "
             << status.message() << "\n";
      }
      out_.flush();
    } else if (style_ == ProgressStyle::kBar) {
      if (outcome == Outcome::kFailed) {
        out_ << "\r\033[K"
             << "FAILED " << job.origin << " (" << job.input
             << "): " << absl::StatusCodeToString(status.code()) << ": "
             << status.message() << "\n";
      }
      const auto now = Clock::now();
      if (done == total_ || outcome == Outcome::kFailed ||
          now - last_draw_ > std::chrono::milliseconds(100)) {
        last_draw_ = now;
        DrawBar(done);
        drawn_final_ = done == total_;
      }
    }
  }

  void Finish() {
    absl::MutexLock lock(&mu_);
    if (style_ == ProgressStyle::kBar) {
      if (!drawn_final_) DrawBar(ok_ + failed_ + skipped_);
      out_ << "\n";
      out_.flush();
    }
  }

 private:
  void DrawBar(int done) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const double elapsed =
        std::chrono::duration<double>(Clock::now() - start_).count();
    const int processed = ok_ + failed_;
    const double rate = elapsed > 0 ? processed / elapsed : 0;
    const int remaining = total_ - done;
    const double eta = processed > 0 ? remaining * (elapsed / processed) : -1.0;
    const int filled =
        total_ > 0
            ? static_cast<int>(static_cast<int64_t>(bar_width_) * done / total_)
            : bar_width_;
    std::string bar(filled, '#');
    bar.append(bar_width_ - filled, '.');
    char line[256];
    std::snprintf(line, sizeof(line),
                  "\r\033[K[%s] %d/%d  ok %d  failed %d  skipped %d  "
                  "%.1f jobs/s  elapsed %s  ETA %s",
                  bar.c_str(), done, total_, ok_, failed_, skipped_, rate,
                  FormatDuration(elapsed).c_str(),
                  remaining == 0 ? "0:00" : FormatDuration(eta).c_str());
    out_ << line;
    out_.flush();
  }

  const ProgressStyle style_;
  const int total_;
  const int bar_width_;
  std::ostream& out_;
  const Clock::time_point start_;
  absl::Mutex mu_;
  int ok_ ABSL_GUARDED_BY(mu_) = 0;
  int failed_ ABSL_GUARDED_BY(mu_) = 0;
  int skipped_ ABSL_GUARDED_BY(mu_) = 0;
  Clock::time_point last_draw_ ABSL_GUARDED_BY(mu_);
  bool drawn_final_ ABSL_GUARDED_BY(mu_) = false;
};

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

}  // namespace

absl::StatusOr<BatchRpc> ParseBatchRpc(const std::string& name) {
  if (name == "transfer") return BatchRpc::kTransfer;
  if (name == "neutralize") return BatchRpc::kNeutralize;
  if (name == "rig") return BatchRpc::kRig;
  if (name == "encode") return BatchRpc::kEncode;
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown batch RPC '", name, "' (transfer, neutralize, rig, encode)"));
}

const char* BatchRpcName(BatchRpc rpc) {
  switch (rpc) {
    case BatchRpc::kTransfer:
      return "transfer";
    case BatchRpc::kNeutralize:
      return "neutralize";
    case BatchRpc::kRig:
      return "rig";
    case BatchRpc::kEncode:
      return "encode";
  }
  return "?";
}

absl::StatusOr<std::vector<BatchJob>> ReadJobsFile(const std::string& path) {
  const std::string ext = LowerExtension(path);
  const bool csv = ext == "csv";
  if (!csv && ext != "jsonl" && ext != "ndjson") {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": jobs files are .csv or .jsonl (by extension)"));
  }
  ASSIGN_OR_RETURN(const std::string text,
                   ReadFileToString(path, int64_t{1} << 30));
  const fs::path base = fs::path(path).parent_path();
  std::vector<BatchJob> jobs;
  std::vector<std::string> header;
  int line_number = 0;
  for (absl::string_view raw : absl::StrSplit(text, '\n')) {
    ++line_number;
    std::string line(absl::StripTrailingAsciiWhitespace(raw));
    const absl::string_view trimmed = absl::StripAsciiWhitespace(line);
    if (trimmed.empty() || trimmed.front() == '#') continue;
    const std::string where = absl::StrCat(path, ":", line_number);
    auto error = [&](const absl::Status& s) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": ", s.message()));
    };
    BatchJob job;
    job.origin = where;
    if (csv) {
      auto fields = SplitCsvLine(line);
      if (!fields.ok()) return error(fields.status());
      if (header.empty()) {
        for (std::string& f : *fields) {
          f = absl::AsciiStrToLower(f);
          if (!IsKnownColumn(f)) {
            return error(absl::InvalidArgumentError(
                absl::StrCat("unknown column '", f,
                             "' (input, output, expression, style_mesh, "
                             "style_neutral, alpha, neutral_face, "
                             "expressions)")));
          }
        }
        header = *std::move(fields);
        if (std::find(header.begin(), header.end(), "input") == header.end() ||
            std::find(header.begin(), header.end(), "output") == header.end()) {
          return error(absl::InvalidArgumentError(
              "the header row needs 'input' and 'output' columns"));
        }
        continue;
      }
      if (fields->size() > header.size()) {
        return error(absl::InvalidArgumentError(absl::StrCat(
            fields->size(), " fields, the header has ", header.size())));
      }
      for (size_t i = 0; i < fields->size(); ++i) {
        if (auto s = SetField(&job, header[i], (*fields)[i]); !s.ok()) {
          return error(s);
        }
      }
    } else {
      const json doc = json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (doc.is_discarded() || !doc.is_object()) {
        return error(absl::InvalidArgumentError("not a JSON object"));
      }
      for (const auto& [key, value] : doc.items()) {
        if (auto s = SetJsonField(&job, key, value); !s.ok()) return error(s);
      }
    }
    if (job.input.empty() || job.output.empty()) {
      return error(absl::InvalidArgumentError("needs an input and an output"));
    }
    job.input = Resolve(base, job.input);
    job.output = Resolve(base, job.output);
    job.style_mesh = Resolve(base, job.style_mesh);
    job.style_neutral = Resolve(base, job.style_neutral);
    job.neutral_face = Resolve(base, job.neutral_face);
    jobs.push_back(std::move(job));
  }
  if (csv && header.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no header row"));
  }
  return jobs;
}

absl::StatusOr<std::vector<BatchJob>> JobsFromInputs(
    const std::string& dir_or_glob, const std::string& output_dir, BatchRpc rpc,
    const std::string& format) {
  std::vector<std::string> inputs;
  std::error_code ec;
  if (fs::is_directory(dir_or_glob, ec)) {
    for (const auto& entry : fs::directory_iterator(dir_or_glob, ec)) {
      if (entry.is_regular_file(ec) && IsMeshFile(entry.path())) {
        inputs.push_back(entry.path().string());
      }
    }
    if (ec) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot list ", dir_or_glob, ": ", ec.message()));
    }
    std::sort(inputs.begin(), inputs.end());
  } else {
    glob_t g{};
    const int rc = glob(dir_or_glob.c_str(), 0, nullptr, &g);
    if (rc == 0) {
      for (size_t i = 0; i < g.gl_pathc; ++i) {
        if (fs::is_regular_file(g.gl_pathv[i], ec)) {
          inputs.emplace_back(g.gl_pathv[i]);
        }
      }
    }
    globfree(&g);
    if (rc != 0 && rc != GLOB_NOMATCH) {
      return absl::InvalidArgumentError(
          absl::StrCat("cannot expand ", dir_or_glob));
    }
  }
  if (inputs.empty()) {
    return absl::NotFoundError(
        absl::StrCat("no mesh files in or matching ", dir_or_glob));
  }
  std::vector<BatchJob> jobs;
  for (const std::string& input : inputs) {
    const fs::path in(input);
    const std::string stem = in.stem().string();
    BatchJob job;
    job.origin = input;
    job.input = input;
    switch (rpc) {
      case BatchRpc::kRig:
        job.output = (fs::path(output_dir) / stem).string();
        break;
      case BatchRpc::kEncode:
        job.output = (fs::path(output_dir) / (stem + ".json")).string();
        break;
      default: {
        const std::string ext =
            format.empty() ? in.extension().string() : "." + format;
        job.output = (fs::path(output_dir) / (stem + ext)).string();
      }
    }
    jobs.push_back(std::move(job));
  }
  return jobs;
}

absl::StatusOr<BatchSummary> RunBatchJobs(FaceTuneClient& client,
                                          const BatchOptions& options,
                                          std::vector<BatchJob> jobs,
                                          std::ostream& progress) {
  // Validate every job before calling anything.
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

  BatchSummary summary;
  summary.rpc = options.rpc;
  summary.total = static_cast<int>(jobs.size());
  const auto start = Clock::now();
  const int64_t retries_before = client.retries();

  // Which jobs run; the others are skipped.
  std::vector<bool> skip(jobs.size(), false);
  Progress report(options.progress, summary.total, options.bar_width, progress);
  bool any_to_run = false;
  for (size_t i = 0; i < jobs.size(); ++i) {
    std::error_code ec;
    skip[i] = options.skip_existing &&
              fs::exists(DoneMarker(options.rpc, jobs[i]), ec);
    any_to_run |= !skip[i];
  }
  if (any_to_run) {
    // Fetch the template once, up front: an unreachable server or an unknown
    // model fails the batch here instead of every job.
    v1::ModelRef ref;
    ref.set_name(options.model.name);
    ref.set_version(options.model.version);
    RETURN_IF_ERROR(client.Template(ref).status());
  }

  std::vector<absl::Status> results(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (skip[i]) {
      report.Done(jobs[i], Progress::Outcome::kSkipped, absl::OkStatus(), 0);
    }
  }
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
      report.Done(
          jobs[i],
          results[i].ok() ? Progress::Outcome::kOk : Progress::Outcome::kFailed,
          results[i], seconds);
    }
  };
  const int threads =
      std::max(1, std::min(options.concurrency, static_cast<int>(jobs.size())));
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  report.Finish();

  for (size_t i = 0; i < jobs.size(); ++i) {
    if (skip[i]) {
      ++summary.skipped;
    } else if (results[i].ok()) {
      ++summary.ok;
    } else {
      ++summary.failed;
      summary.failures.push_back({jobs[i].origin, jobs[i].input, results[i]});
    }
  }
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
