#include "core/eval/report.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

std::string Cell(const ErrorSummary& s, int e, bool best) {
  const auto it = s.per_expression.find(e);
  if (it == s.per_expression.end()) return "-";
  const std::string v = absl::StrFormat("%.3f", it->second);
  return best ? absl::StrCat("**", v, "**") : v;
}

void Table(std::string* md, const std::vector<std::string>& expressions,
           const std::vector<const ErrorSummary*>& cols,
           const std::vector<std::string>& names) {
  absl::StrAppend(md, "| expression |");
  for (const std::string& n : names) absl::StrAppend(md, " ", n, " |");
  absl::StrAppend(md, "\n| --- |");
  for (size_t i = 0; i < names.size(); ++i) absl::StrAppend(md, " ---: |");
  absl::StrAppend(md, "\n");
  for (int e = 0; e < static_cast<int>(expressions.size()); ++e) {
    double best = 1e300;
    bool any = false;
    for (const ErrorSummary* s : cols) {
      const auto it = s->per_expression.find(e);
      if (it != s->per_expression.end()) {
        best = std::min(best, it->second);
        any = true;
      }
    }
    if (!any) continue;
    absl::StrAppend(md, "| ", expressions[e], " |");
    for (const ErrorSummary* s : cols) {
      const auto it = s->per_expression.find(e);
      absl::StrAppend(
          md, " ",
          Cell(*s, e, it != s->per_expression.end() && it->second == best),
          " |");
    }
    absl::StrAppend(md, "\n");
  }
  absl::StrAppend(md, "| **overall** |");
  double best = 1e300;
  for (const ErrorSummary* s : cols) best = std::min(best, s->overall);
  for (const ErrorSummary* s : cols) {
    const std::string v = absl::StrFormat("%.3f", s->overall);
    absl::StrAppend(md, " ",
                    s->overall == best ? absl::StrCat("**", v, "**") : v, " |");
  }
  absl::StrAppend(md, "\n");
}

nlohmann::json SummaryJson(const ErrorSummary& s,
                           const std::vector<std::string>& expressions) {
  nlohmann::json j;
  j["overall_mm"] = s.overall;
  for (const auto& [e, v] : s.per_expression) {
    j["per_expression_mm"][expressions[e]] = v;
    j["count"][expressions[e]] = s.count.at(e);
  }
  return j;
}

}  // namespace

absl::Status ScoreNeutralizer(const Dataset& dataset,
                              const std::vector<int>& subjects,
                              const MeshFn& neutralize, MethodReport* report) {
  ASSIGN_OR_RETURN(report->neutralization,
                   EvaluateNeutralization(dataset, subjects, neutralize));
  ASSIGN_OR_RETURN(report->id_decomp, EvaluateIdentityDecomposition(
                                          dataset, subjects, neutralize));
  report->has_neutralization = true;
  report->has_id_decomp = true;
  return absl::OkStatus();
}

namespace {

// A table of the methods that have the summary `has` says they have, under
// `heading`; nothing when none has it.
void AppendSection(std::string* md, const std::vector<std::string>& expressions,
                   const std::vector<MethodReport>& methods,
                   const std::string& heading, bool MethodReport::*has,
                   ErrorSummary MethodReport::*summary) {
  std::vector<const ErrorSummary*> cols;
  std::vector<std::string> names;
  for (const MethodReport& m : methods) {
    if (!(m.*has)) continue;
    cols.push_back(&(m.*summary));
    names.push_back(m.name);
  }
  if (cols.empty()) return;
  absl::StrAppend(md, heading);
  Table(md, expressions, cols, names);
}

}  // namespace

std::string ReportMarkdown(const std::vector<std::string>& expressions,
                           const std::vector<MethodReport>& methods,
                           const ReportContext& context) {
  std::string md = "# Evaluation report\n\n";
  absl::StrAppend(&md, "- dataset: `", context.dataset, "`\n");
  if (context.split.empty()) {
    absl::StrAppend(&md, "- held-out subjects: ", context.test_subjects,
                    "; transfer triplets: ", context.triplets, "\n");
  } else {
    absl::StrAppend(&md, "- scored split: ", context.split, ", ",
                    context.test_subjects,
                    " subjects; transfer triplets: ", context.triplets, "\n");
  }
  if (!context.dataset_fingerprint.empty()) {
    absl::StrAppend(&md, "- dataset fingerprint: `",
                    context.dataset_fingerprint, "`\n");
  }
  for (const auto& [k, v] : context.extra)
    absl::StrAppend(&md, "- ", k, ": ", v, "\n");
  if (!context.command.empty()) {
    absl::StrAppend(&md, "- command: `", context.command, "`\n");
  }
  bool any_inputs = false;
  for (const MethodReport& m : methods) any_inputs |= !m.inputs.empty();
  if (any_inputs) {
    absl::StrAppend(&md,
                    "\n## Methods and their inputs (besides the target's "
                    "neutral face)\n\n| method | inputs |\n| --- | --- |\n");
    for (const MethodReport& m : methods) {
      if (!m.inputs.empty())
        absl::StrAppend(&md, "| ", m.name, " | ", m.inputs, " |\n");
    }
  }
  absl::StrAppend(&md, "\n## E_transfer (mm, lower is better)\n\n");
  std::vector<const ErrorSummary*> cols;
  std::vector<std::string> names;
  for (const MethodReport& m : methods) {
    cols.push_back(&m.transfer);
    names.push_back(m.name);
  }
  Table(&md, expressions, cols, names);
  if (methods.size() >= 2) {
    absl::StrAppend(&md, "\nRatios of overall E_transfer:");
    for (size_t i = 1; i < methods.size(); ++i) {
      absl::StrAppend(
          &md, absl::StrFormat(
                   " %s / %s = %.3f;", methods[0].name, methods[i].name,
                   methods[0].transfer.overall / methods[i].transfer.overall));
    }
    absl::StrAppend(&md, "\n");
  }
  AppendSection(
      &md, expressions, methods,
      absl::StrFormat("\n## Where the E_transfer error lies: its part on the "
                      "vertices the true expression leaves still (moved < %.1f "
                      "mm; mm, per vertex of the whole face)\n\n",
                      kStillMm),
      &MethodReport::has_transfer_still, &MethodReport::transfer_still);
  AppendSection(&md, expressions, methods, "\n## E_neu (mm)\n\n",
                &MethodReport::has_neutralization,
                &MethodReport::neutralization);
  bool any_id = false;
  for (const MethodReport& m : methods) any_id |= m.has_id_decomp;
  if (any_id) {
    absl::StrAppend(
        &md,
        "\n## E_id_decomp (mm)\n\n| method | E_id_decomp |\n| --- | ---: |\n");
    for (const MethodReport& m : methods) {
      if (m.has_id_decomp) {
        absl::StrAppend(
            &md, absl::StrFormat("| %s | %.3f |\n", m.name, m.id_decomp));
      }
    }
  }
  AppendSection(&md, expressions, methods, "\n## E_rec (mm)\n\n",
                &MethodReport::has_reconstruction,
                &MethodReport::reconstruction);
  return md;
}

std::string ReportJson(const std::vector<std::string>& expressions,
                       const std::vector<MethodReport>& methods,
                       const ReportContext& context) {
  nlohmann::json j;
  j["dataset"] = context.dataset;
  j["command"] = context.command;
  j["test_subjects"] = context.test_subjects;
  j["triplets"] = context.triplets;
  if (!context.split.empty()) j["split"] = context.split;
  if (!context.dataset_fingerprint.empty()) {
    j["dataset_fingerprint"] = context.dataset_fingerprint;
  }
  for (const auto& [k, v] : context.extra) j["extra"][k] = v;
  for (const MethodReport& m : methods) {
    nlohmann::json mj;
    mj["name"] = m.name;
    if (!m.inputs.empty()) mj["inputs"] = m.inputs;
    mj["e_transfer"] = SummaryJson(m.transfer, expressions);
    if (m.has_transfer_still) {
      mj["e_transfer_still_part"] = SummaryJson(m.transfer_still, expressions);
    }
    if (m.has_neutralization)
      mj["e_neu"] = SummaryJson(m.neutralization, expressions);
    if (m.has_id_decomp) mj["e_id_decomp_mm"] = m.id_decomp;
    if (m.has_reconstruction)
      mj["e_rec"] = SummaryJson(m.reconstruction, expressions);
    j["methods"].push_back(mj);
  }
  return j.dump(1);
}

}  // namespace facetune
