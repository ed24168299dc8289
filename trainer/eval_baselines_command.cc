#include "trainer/eval_baselines_command.h"

#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/eval/report.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/baselines.h"
#include "trainer/figures.h"

namespace facetune::trainer {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

struct Method {
  std::string name;
  std::string label;  // for the error maps
  TransferFn fn;
  std::string inputs;  // MethodReport::inputs
};

// The transfer methods' reports, printed as they are scored.
absl::StatusOr<std::vector<MethodReport>> ScoreTransfers(
    const Dataset& ds, const std::vector<Triplet>& triplets,
    const std::vector<Method>& fns) {
  std::vector<MethodReport> methods;
  for (const auto& [name, label, fn, inputs] : fns) {
    const auto t0 = std::chrono::steady_clock::now();
    MethodReport m;
    m.name = name;
    m.inputs = inputs;
    ASSIGN_OR_RETURN(m.transfer, EvaluateTransfer(ds, triplets, fn));
    std::cout << absl::StrFormat("%s: E_transfer %.4f mm (%.1f s)\n", name,
                                 m.transfer.overall, Seconds(t0));
    methods.push_back(std::move(m));
  }
  return methods;
}

// report.md (the transfer table, then the neutralizer's sections) and
// report.json.
absl::Status WriteReports(const EvalBaselinesOptions& options,
                          const Dataset& ds, const HeldOut& held_out,
                          const std::vector<MethodReport>& methods,
                          const MethodReport& neu) {
  std::error_code ec;
  std::filesystem::create_directories(options.report_dir, ec);
  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.split = SplitPartName(options.part);
  ctx.test_subjects =
      static_cast<int>(PartSubjects(held_out.split, options.part).size());
  ctx.triplets = static_cast<int>(held_out.triplets.size());
  ctx.dataset_fingerprint = DatasetFingerprint(ds);
  const SplitOptions& split = options.split;
  ctx.extra["split"] = absl::StrFormat(
      "%d train, %d validation, %d test subjects (test fraction %.2f, "
      "validation fraction %.2f, seed %d)",
      held_out.split.train_subjects.size(), held_out.split.val_subjects.size(),
      held_out.split.test_subjects.size(), split.test_fraction,
      split.val_fraction, split.split_seed);
  ctx.extra["triplet sampling"] =
      absl::StrFormat("%d per expression, seed %d",
                      split.triplets.per_expression, split.triplets.seed);
  // The transfer table holds the transfer methods; the neutralizer has its
  // own sections.
  std::vector<MethodReport> all = methods;
  std::string md = ReportMarkdown(ds.expressions, methods, ctx);
  const std::string md_neu = ReportMarkdown(ds.expressions, {neu}, ctx);
  const size_t cut = md_neu.find("\n## E_neu");
  if (cut != std::string::npos) md += md_neu.substr(cut);
  all.push_back(neu);
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.md", md));
  return WriteFileAtomically(options.report_dir + "/report.json",
                             ReportJson(ds.expressions, all, ctx));
}

}  // namespace

absl::Status RunEvalBaselines(const EvalBaselinesOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  FaceScapeOptions load;
  load.threads = options.threads;
  ASSIGN_OR_RETURN(const Dataset ds, LoadFaceScape(options.data_dir, load));
  std::cout << absl::StrFormat("loaded %d subjects, %d meshes in %.1f s\n",
                               static_cast<int>(ds.subjects.size()),
                               static_cast<int>(ds.samples.size()),
                               Seconds(t0));
  HeldOut held_out = SampleHeldOut(ds, options.split);
  const std::vector<int>& scored = PartSubjects(held_out.split, options.part);
  if (scored.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the ", SplitPartName(options.part), " split has no subjects"));
  }
  if (options.part != SplitPart::kTest) {
    held_out.triplets = SampleTriplets(ds, scored, options.split.triplets);
  }
  std::cout << absl::StrFormat(
      "scoring the %s split: %d subjects, dataset fingerprint %s\n",
      SplitPartName(options.part), scored.size(), DatasetFingerprint(ds));

  std::vector<Method> fns = {
      {"offset copy", "offset", OffsetCopy(), kInputsMeshAndNeutral}};
  if (options.deformation_transfer) {
    fns.push_back({"deformation transfer", "DT", DeformationTransferFn(ds),
                   kInputsMeshAndNeutral});
  }
  // The inputs of transfer by class name: the target and the class.
  ASSIGN_OR_RETURN(TransferFn class_mean,
                   ClassMeanOffsetTransfer(ds, held_out.split.train_subjects));
  fns.push_back({kClassMeanOffsetTransfer, "class-mean", std::move(class_mean),
                 kInputsClassAndTraining});
  ASSIGN_OR_RETURN(const std::vector<MethodReport> methods,
                   ScoreTransfers(ds, held_out.triplets, fns));
  // Neutralization baseline: subtract the training class-mean offset.
  ASSIGN_OR_RETURN(
      const MeshFn neutralize,
      ClassMeanOffsetNeutralizer(ds, held_out.split.train_subjects));
  MethodReport neu;
  neu.name = "class-mean offset";
  RETURN_IF_ERROR(ScoreNeutralizer(ds, scored, neutralize, &neu));
  std::cout << absl::StrFormat(
      "class-mean offset neutralizer: E_neu %.4f mm, E_id_decomp %.4f mm\n",
      neu.neutralization.overall, neu.id_decomp);
  RETURN_IF_ERROR(WriteReports(options, ds, held_out, methods, neu));

  // Error maps for the first triplets of a few distinct expressions.
  std::vector<LabelledTransfer> drawn;
  for (const Method& m : fns) drawn.push_back({m.label, m.fn});
  RETURN_IF_ERROR(WriteTransferErrorMaps(
      ds, held_out.triplets, options.split.triplets.per_expression,
      options.error_map_rows, drawn, options.report_dir + "/error_maps.png"));
  std::cout << "report: " << options.report_dir << "/report.md\n";
  return absl::OkStatus();
}

}  // namespace facetune::trainer
