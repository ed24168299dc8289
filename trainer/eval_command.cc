#include "trainer/eval_command.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/eval/report.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/baselines.h"
#include "trainer/figures.h"
#include "trainer/train_command.h"

namespace facetune {
namespace {

absl::StatusOr<Positions> One(absl::StatusOr<std::vector<Positions>> batch) {
  if (!batch.ok()) return batch.status();
  if (batch->size() != 1) return absl::InternalError("expected one face");
  return std::move(batch->front());
}

}  // namespace

absl::Status RunEval(const EvalCommandOptions& options) {
  ASSIGN_OR_RETURN(const BundleContents bundle, ReadBundle(options.model_path));
  ASSIGN_OR_RETURN(const std::shared_ptr<const FaceModel> model,
                   FaceModel::Create(bundle));
  FaceScapeOptions load;
  load.threads = options.threads;
  load.topology = &model->template_mesh();
  ASSIGN_OR_RETURN(const Dataset ds, LoadFaceScape(options.data_dir, load));
  if (ds.expressions != model->expressions()) {
    return absl::InvalidArgumentError(
        "the dataset's expression classes differ from the model's");
  }
  const Split split = SplitBySubject(ds, options.test_fraction, options.split_seed);
  const std::vector<Triplet> triplets =
      SampleTriplets(ds, split.test_subjects, options.triplets);

  const TransferFn net_transfer =
      [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
    return One(model->Transfer({*in.content_neutral}, StyleFromMesh{*in.style_face}));
  };
  const MeshFn reconstruct = [&](const FaceSample& x) -> absl::StatusOr<Positions> {
    ASSIGN_OR_RETURN(const Codes c, model->Encode({x.positions}));
    return One(model->Decode(c));
  };
  const MeshFn neutralize = [&](const FaceSample& x) -> absl::StatusOr<Positions> {
    return One(model->Neutralize({x.positions}));
  };

  MethodReport net;
  net.name = absl::StrFormat("%s v%d", model->name(), model->version());
  ASSIGN_OR_RETURN(net.transfer, EvaluateTransfer(ds, triplets, net_transfer,
                                                  &net.transfer_still));
  net.has_transfer_still = true;
  net.has_reconstruction = true;
  ASSIGN_OR_RETURN(net.reconstruction,
                   EvaluateReconstruction(ds, split.test_subjects, reconstruct));
  RETURN_IF_ERROR(ScoreNeutralizer(ds, split.test_subjects, neutralize, &net));

  MethodReport offset;
  offset.name = "offset copy / class-mean offset";
  ASSIGN_OR_RETURN(offset.transfer, EvaluateTransfer(ds, triplets, OffsetCopy(),
                                                     &offset.transfer_still));
  offset.has_transfer_still = true;
  ASSIGN_OR_RETURN(const MeshFn class_mean,
                   ClassMeanOffsetNeutralizer(ds, split.train_subjects));
  RETURN_IF_ERROR(ScoreNeutralizer(ds, split.test_subjects, class_mean, &offset));
  // Transfer-only columns, each with its still-vertex part, printed as
  // they are scored.
  std::vector<MethodReport> methods = {net};
  auto score = [&](const std::string& mode,
                   const TransferFn& fn) -> absl::Status {
    MethodReport r;
    r.name = absl::StrCat(net.name, ", ", mode);
    ASSIGN_OR_RETURN(r.transfer,
                     EvaluateTransfer(ds, triplets, fn, &r.transfer_still));
    r.has_transfer_still = true;
    std::cout << absl::StrFormat("%s: E_transfer %.4f mm (ratio %.3f)\n", mode,
                                 r.transfer.overall,
                                 r.transfer.overall / offset.transfer.overall);
    methods.push_back(std::move(r));
    return absl::OkStatus();
  };
  // The same model given the style subject's neutral too, as offset copy is
  // (FaceModel::TransferRelative).
  RETURN_IF_ERROR(
      score("relative to the source's neutral",
            [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
              return One(model->TransferRelative(
                  {*in.content_neutral}, *in.style_face, *in.style_neutral));
            }));
  if (options.support_mm > 0) {
    // And keeping the source's support (StyleFromChange, Style.change).
    RETURN_IF_ERROR(score(
        absl::StrFormat("relative with the source's support (%g mm)",
                        options.support_mm),
        [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
          return One(model->TransferRelative({*in.content_neutral},
                                             *in.style_face, *in.style_neutral,
                                             1.0f, options.support_mm));
        }));
    // Experiment: from a mesh alone, with the support estimated from the
    // model's own neutralization of the source (no source neutral given).
    RETURN_IF_ERROR(score(
        absl::StrFormat("from a mesh, support of its neutralization (%g mm)",
                        options.support_mm),
        [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
          ASSIGN_OR_RETURN(const Positions rest,
                           One(model->Neutralize({*in.style_face})));
          ASSIGN_OR_RETURN(const Positions y,
                           One(model->Transfer({*in.content_neutral},
                                               StyleFromMesh{*in.style_face})));
          return KeepSourceSupport(*in.content_neutral, y, *in.style_face, rest,
                                   options.support_mm);
        }));
  }
  // By class name: the class's mean style code, no source face at all (what
  // the service's Transfer with style.expression and GenerateRig do).
  // Only when the model knows every class of the dataset by name.
  bool classes_known = true;
  for (const Triplet& t : triplets) {
    classes_known &=
        std::count(model->expressions().begin(), model->expressions().end(),
                   ds.expressions[t.expression]) > 0;
  }
  if (classes_known) {
    RETURN_IF_ERROR(
        score("by class name",
              [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
                return One(model->Transfer(
                    {*in.content_neutral},
                    StyleFromClass{ds.expressions[in.expression]}));
              }));
  }
  methods.push_back(offset);
  if (options.deformation_transfer) {
    MethodReport dt;
    dt.name = "deformation transfer";
    ASSIGN_OR_RETURN(dt.transfer,
                     EvaluateTransfer(ds, triplets, DeformationTransferFn(ds)));
    std::cout << absl::StrFormat("deformation transfer: E_transfer %.4f mm\n",
                                 dt.transfer.overall);
    methods.push_back(std::move(dt));
  }
  std::vector<std::string> unseen_names;
  if (!bundle.training_config_json.empty()) {
    const auto config = nlohmann::json::parse(bundle.training_config_json, nullptr,
                                              /*allow_exceptions=*/false);
    if (config.is_object() && config.contains("unseen_expressions") &&
        config["unseen_expressions"].is_array()) {
      for (const auto& n : config["unseen_expressions"]) {
        if (n.is_string()) unseen_names.push_back(n.get<std::string>());
      }
    }
  }
  ASSIGN_OR_RETURN(const std::vector<int> unseen, ClassIndices(ds, unseen_names));
  const std::string unseen_line = UnseenSummary(ds, unseen, net.transfer, offset.transfer);
  if (!unseen_line.empty()) std::cout << unseen_line << "\n";
  std::cout << absl::StrFormat(
      "E_transfer %.4f mm (offset copy %.4f, ratio %.3f); E_rec %.4f mm; "
      "E_neu %.4f mm (class-mean offset %.4f); E_id_decomp %.4f mm (%.4f)\n",
      net.transfer.overall, offset.transfer.overall,
      net.transfer.overall / offset.transfer.overall, net.reconstruction.overall,
      net.neutralization.overall, offset.neutralization.overall, net.id_decomp,
      offset.id_decomp);

  std::error_code ec;
  std::filesystem::create_directories(options.report_dir, ec);
  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.test_subjects = static_cast<int>(split.test_subjects.size());
  ctx.triplets = static_cast<int>(triplets.size());
  ctx.extra["model"] = options.model_path;
  if (!unseen_line.empty()) ctx.extra["unseen styles"] = unseen_line;
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.md",
                                      ReportMarkdown(ds.expressions, methods, ctx)));
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.json",
                                      ReportJson(ds.expressions, methods, ctx)));
  std::vector<Triplet> shown;
  std::vector<std::vector<NamedPrediction>> preds;
  const int stride = std::max(1, options.triplets.per_expression) * 4;
  for (size_t i = 0; i < triplets.size() &&
                     static_cast<int>(shown.size()) < options.error_map_rows;
       i += stride) {
    const Triplet& t = triplets[i];
    TransferInputs in{&ds.samples[ds.Find(t.content_subject, 0)].positions,
                      &ds.samples[ds.Find(t.style_subject, t.expression)].positions,
                      &ds.samples[ds.Find(t.style_subject, 0)].positions,
                      t.content_subject};
    ASSIGN_OR_RETURN(Positions a, net_transfer(in));
    ASSIGN_OR_RETURN(Positions b, OffsetCopy()(in));
    shown.push_back(t);
    preds.push_back({{"net", std::move(a)}, {"offset", std::move(b)}});
  }
  if (!shown.empty()) {
    RETURN_IF_ERROR(WriteErrorMaps(ds, shown, preds,
                                   options.report_dir + "/error_maps.png"));
  }
  std::cout << "report: " << options.report_dir << "/report.md\n";
  return absl::OkStatus();
}

}  // namespace facetune
