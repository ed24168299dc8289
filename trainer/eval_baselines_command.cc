#include "trainer/eval_baselines_command.h"

#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>

#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "trainer/baselines.h"
#include "core/eval/report.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/figures.h"

namespace facetune {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

}  // namespace

absl::Status RunEvalBaselines(const EvalBaselinesOptions& options) {
  auto t0 = std::chrono::steady_clock::now();
  FaceScapeOptions load;
  load.threads = options.threads;
  ASSIGN_OR_RETURN(const Dataset ds, LoadFaceScape(options.data_dir, load));
  std::cout << absl::StrFormat("loaded %d subjects, %d meshes in %.1f s\n",
                               static_cast<int>(ds.subjects.size()),
                               static_cast<int>(ds.samples.size()), Seconds(t0));
  const Split split = SplitBySubject(ds, options.test_fraction, options.split_seed);
  const std::vector<Triplet> triplets =
      SampleTriplets(ds, split.test_subjects, options.triplets);

  std::vector<MethodReport> methods;
  struct Method {
    std::string name;
    std::string label;  // for the error maps
    TransferFn fn;
  };
  std::vector<Method> fns = {{"offset copy", "offset", OffsetCopy()}};
  if (options.deformation_transfer) {
    fns.push_back({"deformation transfer", "DT", DeformationTransferFn(ds)});
  }
  for (const auto& [name, label, fn] : fns) {
    t0 = std::chrono::steady_clock::now();
    MethodReport m;
    m.name = name;
    ASSIGN_OR_RETURN(m.transfer, EvaluateTransfer(ds, triplets, fn));
    std::cout << absl::StrFormat("%s: E_transfer %.4f mm (%.1f s)\n", name,
                                 m.transfer.overall, Seconds(t0));
    methods.push_back(std::move(m));
  }
  // Neutralization baseline: subtract the training class-mean offset.
  ASSIGN_OR_RETURN(const MeshFn neutralize,
                   ClassMeanOffsetNeutralizer(ds, split.train_subjects));
  MethodReport neu;
  neu.name = "class-mean offset";
  RETURN_IF_ERROR(ScoreNeutralizer(ds, split.test_subjects, neutralize, &neu));
  std::cout << absl::StrFormat(
      "class-mean offset neutralizer: E_neu %.4f mm, E_id_decomp %.4f mm\n",
      neu.neutralization.overall, neu.id_decomp);

  std::error_code ec;
  std::filesystem::create_directories(options.report_dir, ec);
  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.test_subjects = static_cast<int>(split.test_subjects.size());
  ctx.triplets = static_cast<int>(triplets.size());
  ctx.extra["split"] = absl::StrFormat("test fraction %.2f, seed %d",
                                       options.test_fraction, options.split_seed);
  ctx.extra["triplet sampling"] =
      absl::StrFormat("%d per expression, seed %d", options.triplets.per_expression,
                      options.triplets.seed);
  // The transfer table holds the transfer methods; the neutralizer has its
  // own sections.
  std::vector<MethodReport> all = methods;
  const std::string md_transfer = ReportMarkdown(ds.expressions, methods, ctx);
  std::vector<MethodReport> neu_only = {neu};
  std::string md = md_transfer;
  const std::string md_neu = ReportMarkdown(ds.expressions, neu_only, ctx);
  const size_t cut = md_neu.find("\n## E_neu");
  if (cut != std::string::npos) md += md_neu.substr(cut);
  all.push_back(neu);
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.md", md));
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.json",
                                      ReportJson(ds.expressions, all, ctx)));

  // Error maps for the first triplets of a few distinct expressions.
  std::vector<Triplet> shown;
  std::vector<std::vector<NamedPrediction>> preds;
  const int stride = std::max(1, options.triplets.per_expression);
  for (size_t i = 0; i < triplets.size() &&
                     static_cast<int>(shown.size()) < options.error_map_rows;
       i += stride * 4) {
    const Triplet& t = triplets[i];
    TransferInputs in{&ds.samples[ds.Find(t.content_subject, 0)].positions,
                      &ds.samples[ds.Find(t.style_subject, t.expression)].positions,
                      &ds.samples[ds.Find(t.style_subject, 0)].positions,
                      t.content_subject};
    std::vector<NamedPrediction> row;
    for (const Method& m : fns) {
      ASSIGN_OR_RETURN(Positions p, m.fn(in));
      row.push_back({m.label, std::move(p)});
    }
    shown.push_back(t);
    preds.push_back(std::move(row));
  }
  RETURN_IF_ERROR(WriteErrorMaps(ds, shown, preds,
                                 options.report_dir + "/error_maps.png"));
  std::cout << "report: " << options.report_dir << "/report.md\n";
  return absl::OkStatus();
}

}  // namespace facetune
