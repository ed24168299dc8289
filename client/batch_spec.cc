#include "client/batch_spec.h"

#include <algorithm>
#include <filesystem>
#include <iterator>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/glob.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "nlohmann/json.hpp"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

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
    // A number; its value is the server's to check (alpha must be finite).
    if (!absl::SimpleAtof(value, &alpha)) {
      return absl::InvalidArgumentError(
          absl::StrCat("alpha '", value, "' is not a number"));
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
    if (!value.is_number()) {  // JSON has no NaN or infinity
      return absl::InvalidArgumentError("\"alpha\" must be a number");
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

// The header row of a CSV jobs file: known column names, lower-cased,
// among them input and output.
absl::StatusOr<std::vector<std::string>> ParseCsvHeader(
    std::vector<std::string> fields) {
  for (std::string& f : fields) {
    f = absl::AsciiStrToLower(f);
    if (!IsKnownColumn(f)) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown column '", f,
                       "' (input, output, expression, style_mesh, "
                       "style_neutral, alpha, neutral_face, expressions)"));
    }
  }
  if (std::find(fields.begin(), fields.end(), "input") == fields.end() ||
      std::find(fields.begin(), fields.end(), "output") == fields.end()) {
    return absl::InvalidArgumentError(
        "the header row needs 'input' and 'output' columns");
  }
  return fields;
}

// A CSV job line's fields, by the header's columns.
absl::Status SetCsvFields(const std::vector<std::string>& header,
                          const std::vector<std::string>& fields,
                          BatchJob* job) {
  if (fields.size() > header.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(fields.size(), " fields, the header has ", header.size()));
  }
  for (size_t i = 0; i < fields.size(); ++i) {
    RETURN_IF_ERROR(SetField(job, header[i], fields[i]));
  }
  return absl::OkStatus();
}

// A JSONL job line: one object.
absl::Status SetJsonFields(const std::string& line, BatchJob* job) {
  const json doc = json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) {
    return absl::InvalidArgumentError("not a JSON object");
  }
  for (const auto& [key, value] : doc.items()) {
    RETURN_IF_ERROR(SetJsonField(job, key, value));
  }
  return absl::OkStatus();
}

// One non-blank, non-comment line of a jobs file into *job; true when it
// is a job. A CSV file's first such line is its header: stored in *header,
// false.
absl::StatusOr<bool> ParseJobLine(bool csv, const std::string& line,
                                  std::vector<std::string>* header,
                                  BatchJob* job) {
  if (csv) {
    ASSIGN_OR_RETURN(std::vector<std::string> fields, SplitCsvLine(line));
    if (header->empty()) {
      ASSIGN_OR_RETURN(*header, ParseCsvHeader(std::move(fields)));
      return false;
    }
    RETURN_IF_ERROR(SetCsvFields(*header, fields, job));
  } else {
    RETURN_IF_ERROR(SetJsonFields(line, job));
  }
  if (job->input.empty() || job->output.empty()) {
    return absl::InvalidArgumentError("needs an input and an output");
  }
  return true;
}

// The job's paths, relative ones resolved against `base`.
void ResolvePaths(const fs::path& base, BatchJob* job) {
  job->input = Resolve(base, job->input);
  job->output = Resolve(base, job->output);
  job->style_mesh = Resolve(base, job->style_mesh);
  job->style_neutral = Resolve(base, job->style_neutral);
  job->neutral_face = Resolve(base, job->neutral_face);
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
    BatchJob job;
    job.origin = where;
    const absl::StatusOr<bool> is_job = ParseJobLine(csv, line, &header, &job);
    if (!is_job.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": ", is_job.status().message()));
    }
    if (!*is_job) continue;
    ResolvePaths(base, &job);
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
  ASSIGN_OR_RETURN(const std::vector<std::string> inputs,
                   ListInputFiles(dir_or_glob));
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

}  // namespace facetune::client
