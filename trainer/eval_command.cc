#include "trainer/eval_command.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/eval/report.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/baselines.h"
#include "trainer/eval_split.h"
#include "trainer/figures.h"
#include "trainer/model_bundle.h"
#include "trainer/train_command.h"

namespace facetune::trainer {
namespace {

absl::StatusOr<Positions> One(absl::StatusOr<std::vector<Positions>> batch) {
  if (!batch.ok()) return batch.status();
  if (batch->size() != 1) return absl::InternalError("expected one face");
  return std::move(batch->front());
}

absl::StatusOr<Positions> One(absl::StatusOr<TransferResult> result) {
  if (!result.ok()) return result.status();
  return One(std::move(result->faces));
}

// What `eval` scores: the bundle's model on a dataset of its topology.
struct Evaluation {
  BundleContents bundle;
  std::shared_ptr<const FaceModel> model;
  Dataset dataset;
  EvalSplit scored;  // which subjects are scored, and why
  HeldOut held_out;  // scored.split and the triplets over scored.subjects
};

absl::Status Load(const EvalCommandOptions& options, Evaluation* e) {
  ASSIGN_OR_RETURN(e->bundle, ReadBundle(options.model_path));
  ASSIGN_OR_RETURN(e->model, FaceModel::Create(e->bundle));
  ASSIGN_OR_RETURN(e->dataset, LoadDatasetForBundle(e->bundle, options.data_dir,
                                                    options.threads));
  EvalSplitRequest request;
  request.part = options.part;
  request.split = options.split;
  request.test_fraction_given = options.test_fraction_given;
  request.val_fraction_given = options.val_fraction_given;
  request.split_seed_given = options.split_seed_given;
  ASSIGN_OR_RETURN(e->scored,
                   ResolveEvalSplit(e->bundle.split, e->dataset, request));
  std::cout << "split: " << e->scored.description << "\n";
  for (const std::string& w : e->scored.warnings) {
    std::cerr << "warning: " << w << "\n";
  }
  e->held_out.split = e->scored.split;
  e->held_out.triplets =
      SampleTriplets(e->dataset, e->scored.subjects, options.split.triplets);
  return absl::OkStatus();
}

// The model's transfer (Transfer from a mesh), reconstruction and
// neutralization.
absl::StatusOr<MethodReport> ScoreModel(const Evaluation& e) {
  const FaceModel& model = *e.model;
  const Dataset& ds = e.dataset;
  const MeshFn reconstruct =
      [&](const FaceSample& x) -> absl::StatusOr<Positions> {
    ASSIGN_OR_RETURN(std::vector<FaceCodes> c, model.Encode({{x.positions}}));
    return One(model.Decode({std::move(c)}));
  };
  const MeshFn neutralize =
      [&](const FaceSample& x) -> absl::StatusOr<Positions> {
    return One(model.Neutralize({{x.positions}}));
  };
  MethodReport net;
  net.name = absl::StrFormat("%s v%d", model.name(), model.version());
  net.inputs = kInputsMeshAlone;
  ASSIGN_OR_RETURN(net.transfer, EvaluateTransfer(ds, e.held_out.triplets,
                                                  FaceModelTransfer(e.model),
                                                  &net.transfer_still));
  net.has_transfer_still = true;
  net.has_reconstruction = true;
  const std::vector<int>& scored = e.scored.subjects;
  ASSIGN_OR_RETURN(net.reconstruction,
                   EvaluateReconstruction(ds, scored, reconstruct));
  RETURN_IF_ERROR(ScoreNeutralizer(ds, scored, neutralize, &net));
  return net;
}

// Offset copy and the class-mean offset neutralizer.
absl::StatusOr<MethodReport> ScoreOffset(const Evaluation& e) {
  const Dataset& ds = e.dataset;
  MethodReport offset;
  offset.name = "offset copy / class-mean offset";
  offset.inputs = kInputsMeshAndNeutral;
  ASSIGN_OR_RETURN(offset.transfer,
                   EvaluateTransfer(ds, e.held_out.triplets, OffsetCopy(),
                                    &offset.transfer_still));
  offset.has_transfer_still = true;
  ASSIGN_OR_RETURN(
      const MeshFn class_mean,
      ClassMeanOffsetNeutralizer(ds, e.held_out.split.train_subjects));
  RETURN_IF_ERROR(ScoreNeutralizer(ds, e.scored.subjects, class_mean, &offset));
  return offset;
}

// The model's other transfer modes, named after `net`, each with its
// still-vertex part, printed as they are scored.
absl::StatusOr<std::vector<MethodReport>> ScoreModes(
    const EvalCommandOptions& options, const Evaluation& e,
    const MethodReport& net, const MethodReport& offset) {
  const FaceModel& model = *e.model;
  const Dataset& ds = e.dataset;
  std::vector<MethodReport> methods;
  auto score = [&](const std::string& mode, const char* inputs,
                   const TransferFn& fn) -> absl::Status {
    MethodReport r;
    r.name = absl::StrCat(net.name, ", ", mode);
    r.inputs = inputs;
    ASSIGN_OR_RETURN(r.transfer, EvaluateTransfer(ds, e.held_out.triplets, fn,
                                                  &r.transfer_still));
    r.has_transfer_still = true;
    std::cout << absl::StrFormat("%s: E_transfer %.4f mm (ratio %.3f)\n", mode,
                                 r.transfer.overall,
                                 r.transfer.overall / offset.transfer.overall);
    methods.push_back(std::move(r));
    return absl::OkStatus();
  };
  // The same model given the style subject's neutral too, as offset copy is
  // (Transfer with StyleFromChange, support off).
  RETURN_IF_ERROR(
      score("relative to the source's neutral", kInputsMeshAndNeutral,
            [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
              return One(model.Transfer(
                  {{*in.content_neutral},
                   StyleFromChange{*in.style_face, *in.style_neutral, 0.0f}}));
            }));
  const float support_mm = options.support_mm;
  if (support_mm > 0) {
    // And keeping the source's support (StyleFromChange, Style.change).
    RETURN_IF_ERROR(score(
        absl::StrFormat("relative with the source's support (%g mm)",
                        support_mm),
        kInputsMeshAndNeutral,
        [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
          return One(
              model.Transfer({{*in.content_neutral},
                              StyleFromChange{*in.style_face, *in.style_neutral,
                                              support_mm}}));
        }));
    // Experiment: from a mesh alone, with the support estimated from the
    // model's own neutralization of the source (no source neutral given).
    RETURN_IF_ERROR(score(
        absl::StrFormat("from a mesh, support of its neutralization (%g mm)",
                        support_mm),
        kInputsMeshAlone,
        [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
          ASSIGN_OR_RETURN(const Positions rest,
                           One(model.Neutralize({{*in.style_face}})));
          ASSIGN_OR_RETURN(
              const Positions y,
              One(model.Transfer(
                  {{*in.content_neutral}, StyleFromMesh{*in.style_face}})));
          return KeepSourceSupport(*in.content_neutral, y, *in.style_face, rest,
                                   support_mm);
        }));
  }
  // By class name: the class's mean style code, no source face at all (what
  // the service's Transfer with style.expression and GenerateRig do).
  // Only when the model knows every class of the dataset by name.
  bool classes_known = true;
  for (const Triplet& t : e.held_out.triplets) {
    classes_known &=
        std::count(model.expressions().begin(), model.expressions().end(),
                   ds.expressions[t.expression]) > 0;
  }
  if (classes_known) {
    RETURN_IF_ERROR(score(
        "by class name", kInputsClassName,
        [&](const TransferInputs& in) -> absl::StatusOr<Positions> {
          return One(
              model.Transfer({{*in.content_neutral},
                              StyleFromClass{ds.expressions[in.expression]}}));
        }));
  }
  return methods;
}

// The training preset the bundle's training config names; "unknown" for a
// config without one.
std::string PresetName(const BundleContents& bundle) {
  const auto config =
      nlohmann::json::parse(bundle.training_config_json, nullptr,
                            /*allow_exceptions=*/false);
  if (config.is_object() && config.contains("preset") &&
      config["preset"].is_string()) {
    return config["preset"].get<std::string>();
  }
  return "unknown";
}

// The expressions the bundle's training held out (its training config's
// "unseen_expressions"); none for a config without them.
std::vector<std::string> UnseenNames(const BundleContents& bundle) {
  std::vector<std::string> names;
  if (bundle.training_config_json.empty()) return names;
  const auto config =
      nlohmann::json::parse(bundle.training_config_json, nullptr,
                            /*allow_exceptions=*/false);
  if (config.is_object() && config.contains("unseen_expressions") &&
      config["unseen_expressions"].is_array()) {
    for (const auto& n : config["unseen_expressions"]) {
      if (n.is_string()) names.push_back(n.get<std::string>());
    }
  }
  return names;
}

absl::Status WriteReports(const EvalCommandOptions& options,
                          const Evaluation& e,
                          const std::vector<MethodReport>& methods,
                          const std::string& unseen_line) {
  const Dataset& ds = e.dataset;
  std::error_code ec;
  std::filesystem::create_directories(options.report_dir, ec);
  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.split = SplitPartName(e.scored.part);
  ctx.test_subjects = static_cast<int>(e.scored.subjects.size());
  ctx.triplets = static_cast<int>(e.held_out.triplets.size());
  ctx.dataset_fingerprint = e.scored.fingerprint;
  ctx.extra["split"] = e.scored.description;
  for (size_t i = 0; i < e.scored.warnings.size(); ++i) {
    ctx.extra[absl::StrCat("warning ", i + 1)] = e.scored.warnings[i];
  }
  ctx.extra["model"] =
      absl::StrCat(options.model_path, " (", e.bundle.name, " v",
                   e.bundle.version, ", preset ", PresetName(e.bundle), ")");
  if (!unseen_line.empty()) ctx.extra["unseen styles"] = unseen_line;
  RETURN_IF_ERROR(
      WriteFileAtomically(options.report_dir + "/report.md",
                          ReportMarkdown(ds.expressions, methods, ctx)));
  RETURN_IF_ERROR(
      WriteFileAtomically(options.report_dir + "/report.json",
                          ReportJson(ds.expressions, methods, ctx)));
  if (options.error_map_rows > 0 && !e.held_out.triplets.empty()) {
    RETURN_IF_ERROR(WriteTransferErrorMaps(
        ds, e.held_out.triplets, options.split.triplets.per_expression,
        options.error_map_rows,
        {{"net", FaceModelTransfer(e.model)}, {"offset", OffsetCopy()}},
        options.report_dir + "/error_maps.png"));
  }
  std::cout << absl::StrFormat(
      "scored the %s split: %d subjects, %d triplets, dataset fingerprint "
      "%s%s\n",
      ctx.split, ctx.test_subjects, ctx.triplets, ctx.dataset_fingerprint,
      e.scored.stored ? " (the bundle's training data, its stored split)" : "");
  std::cout << "report: " << options.report_dir << "/report.md\n";
  return absl::OkStatus();
}

}  // namespace

absl::Status RunEval(const EvalCommandOptions& options) {
  Evaluation e;
  RETURN_IF_ERROR(Load(options, &e));
  const Dataset& ds = e.dataset;
  ASSIGN_OR_RETURN(const MethodReport net, ScoreModel(e));
  ASSIGN_OR_RETURN(const MethodReport offset, ScoreOffset(e));
  std::vector<MethodReport> methods = {net};
  ASSIGN_OR_RETURN(std::vector<MethodReport> modes,
                   ScoreModes(options, e, net, offset));
  for (MethodReport& m : modes) methods.push_back(std::move(m));
  methods.push_back(offset);
  {
    // The baseline with the inputs of transfer by class name.
    MethodReport class_mean;
    class_mean.name = kClassMeanOffsetTransfer;
    class_mean.inputs = kInputsClassAndTraining;
    ASSIGN_OR_RETURN(
        const TransferFn fn,
        ClassMeanOffsetTransfer(ds, e.held_out.split.train_subjects));
    ASSIGN_OR_RETURN(class_mean.transfer,
                     EvaluateTransfer(ds, e.held_out.triplets, fn));
    std::cout << absl::StrFormat(
        "%s: E_transfer %.4f mm (ratio %.3f)\n", class_mean.name,
        class_mean.transfer.overall,
        class_mean.transfer.overall / offset.transfer.overall);
    methods.push_back(std::move(class_mean));
  }
  if (options.deformation_transfer) {
    MethodReport dt;
    dt.name = "deformation transfer";
    dt.inputs = kInputsMeshAndNeutral;
    ASSIGN_OR_RETURN(dt.transfer, EvaluateTransfer(ds, e.held_out.triplets,
                                                   DeformationTransferFn(ds)));
    std::cout << absl::StrFormat("deformation transfer: E_transfer %.4f mm\n",
                                 dt.transfer.overall);
    methods.push_back(std::move(dt));
  }
  ASSIGN_OR_RETURN(const std::vector<int> unseen,
                   ClassIndices(ds, UnseenNames(e.bundle)));
  const std::string unseen_line =
      UnseenSummary(ds, unseen, net.transfer, offset.transfer);
  if (!unseen_line.empty()) std::cout << unseen_line << "\n";
  std::cout << absl::StrFormat(
      "E_transfer %.4f mm (offset copy %.4f, ratio %.3f); E_rec %.4f mm; "
      "E_neu %.4f mm (class-mean offset %.4f); E_id_decomp %.4f mm (%.4f)\n",
      net.transfer.overall, offset.transfer.overall,
      net.transfer.overall / offset.transfer.overall,
      net.reconstruction.overall, net.neutralization.overall,
      offset.neutralization.overall, net.id_decomp, offset.id_decomp);
  return WriteReports(options, e, methods, unseen_line);
}

}  // namespace facetune::trainer
