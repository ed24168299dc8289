// Evaluation reports: a JSON document and a Markdown table in the shape of
// the FaceTuneGAN paper's Table 4 (one row per expression, methods side by
// side, errors in mm).
#ifndef FACETUNE_CORE_EVAL_REPORT_H_
#define FACETUNE_CORE_EVAL_REPORT_H_

#include <map>
#include <string>
#include <vector>

#include "core/eval/metrics.h"

namespace facetune {

struct MethodReport {
  std::string name;
  // What the method is given besides the target's neutral face, e.g. "the
  // source's expression mesh alone", "the class name"; reports list it
  // beside the name. Empty: not said.
  std::string inputs;
  ErrorSummary transfer;  // E_transfer (Eq. 14)
  // Its part on the vertices the truth leaves still (EvaluateTransfer).
  bool has_transfer_still = false;
  ErrorSummary transfer_still;
  bool has_neutralization = false;
  ErrorSummary neutralization;  // E_neu (Eq. 13)
  bool has_id_decomp = false;
  double id_decomp = 0;  // E_id_decomp (Eq. 12)
  bool has_reconstruction = false;
  ErrorSummary reconstruction;  // E_rec (Eq. 11)
};

// Scores a neutralizer over `subjects` into `report`: E_neu (Eq. 13) and
// E_id_decomp (Eq. 12, with the neutralizer as the decomposition).
absl::Status ScoreNeutralizer(const Dataset& dataset,
                              const std::vector<int>& subjects,
                              const MeshFn& neutralize, MethodReport* report);

struct ReportContext {
  std::string dataset;    // path or name
  std::string command;    // the command line that produced it
  int test_subjects = 0;  // the scored subjects (JSON "test_subjects")
  int triplets = 0;
  // The part of the split scored ("test", "validation"); empty: not said
  // (the report then says "held-out subjects").
  std::string split;
  std::string dataset_fingerprint;  // DatasetFingerprint; empty: not said
  std::map<std::string, std::string> extra;  // more key/value facts
};

// Markdown: a facts list, the methods' inputs (where said), then the E_transfer
// table (expressions x methods, best per row in bold, the first method's ratio
// to each other method), then E_neu / E_id_decomp / E_rec where present.
std::string ReportMarkdown(const std::vector<std::string>& expressions,
                           const std::vector<MethodReport>& methods,
                           const ReportContext& context);

// The same content as JSON.
std::string ReportJson(const std::vector<std::string>& expressions,
                       const std::vector<MethodReport>& methods,
                       const ReportContext& context);

}  // namespace facetune

#endif  // FACETUNE_CORE_EVAL_REPORT_H_
