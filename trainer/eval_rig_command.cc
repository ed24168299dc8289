#include "trainer/eval_rig_command.h"

#include <array>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/arkit_names.h"
#include "core/data/dataset.h"
#include "core/data/ict_synth.h"
#include "core/eval/deformation_transfer.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/eval_split.h"

namespace facetune::trainer {
namespace {

// The rigs compared, in report order.
enum Method {
  kDelivered,
  kOnNeutral,
  kNoSupport,
  kIctOffset,
  kIctDt,
  kFloor,
  kMethods
};
constexpr std::array<const char*, kMethods> kMethodKeys = {
    "rig",
    "rig_deltas_on_neutral",
    "rig_without_class_support",
    "ict_offset_copy",
    "ict_deformation_transfer",
    "floor_population_style"};
constexpr std::array<const char*, kMethods> kMethodNames = {
    "model rig as generated (its neutral reconstruction + deltas)",
    "model rig's deltas on the face's own neutral",
    "model rig as generated without its class support (the network's "
    "shapes as they are)",
    "offset copy of ICT's shapes onto the face",
    "deformation transfer of ICT's shapes onto the face",
    "floor: the generator's shapes for the face at the population's style "
    "(intensity 1, no asymmetry), what is left without the person's own"};

// What eval-rig needs loaded: the model, the data and its generator.
struct RigEvaluation {
  BundleContents bundle;
  std::shared_ptr<const FaceModel> model;
  Dataset dataset;
  std::unique_ptr<IctSynth> synth;
  EvalSplit scored;
};

absl::Status Load(const EvalRigOptions& options, RigEvaluation* e) {
  ASSIGN_OR_RETURN(e->bundle, ReadBundle(options.model_path));
  ASSIGN_OR_RETURN(e->model, FaceModel::Create(e->bundle));
  ASSIGN_OR_RETURN(e->dataset, LoadDatasetForBundle(e->bundle, options.data_dir,
                                                    options.threads));
  ASSIGN_OR_RETURN(const std::string meta,
                   ReadFileToString(options.data_dir + "/metadata.json"));
  ASSIGN_OR_RETURN(SynthOptions synth_options, SynthOptionsFromMetadata(meta));
  if (synth_options.expressions != ExpressionSet::kIctShapes) {
    return absl::InvalidArgumentError(absl::StrCat(
        options.data_dir,
        " is not an ICT shape set (facetune-train synth --expressions ict)"));
  }
  if (synth_options.noise_mm > 0) {
    // Supports and blends are defined on clean shapes.
    return absl::InvalidArgumentError(absl::StrCat(
        options.data_dir, " has scan noise (", synth_options.noise_mm,
        " mm): eval-rig scores clean ICT shape sets"));
  }
  synth_options.threads = options.threads;
  ASSIGN_OR_RETURN(IctModel ict,
                   LoadIctModel(options.ict_dir, options.threads));
  ASSIGN_OR_RETURN(IctSynth synth,
                   IctSynth::Create(std::move(ict), synth_options));
  e->synth = std::make_unique<IctSynth>(std::move(synth));
  std::vector<std::string> names;
  for (const ExpressionRecipe& r : e->synth->recipes()) names.push_back(r.name);
  if (names != e->dataset.expressions) {
    return absl::InvalidArgumentError(
        "the dataset's classes are not this ICT model's shapes");
  }
  for (size_t i = 0; i < e->dataset.subjects.size(); ++i) {
    if (e->dataset.subjects[i] != absl::StrFormat("subject_%03d", i)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "subject ", e->dataset.subjects[i], " is not number ", i,
          " of the generator: the dataset is not as synth wrote it"));
    }
  }
  EvalSplitRequest request;
  request.part = options.part;
  ASSIGN_OR_RETURN(e->scored,
                   ResolveEvalSplit(e->bundle.split, e->dataset, request));
  std::cout << "split: " << e->scored.description << "\n";
  for (const std::string& w : e->scored.warnings) {
    std::cerr << "warning: " << w << "\n";
  }
  return absl::OkStatus();
}

// The errors of one subject's rigs: per shape [53][kMethods] on the
// shape's support, and per combination on its support and the whole face.
struct SubjectScores {
  std::vector<std::array<double, kMethods>> shape;
  std::vector<int> support;  // vertices per shape
  std::vector<std::pair<int, std::array<double, kMethods>>> combination;
  std::vector<std::pair<int, std::array<double, kMethods>>> combination_face;
};

// Every method's rig for one face: [kMethods][54] whole faces (index 0: the
// rig's neutral), and the positions a weight vector gives (kFloor's are not
// a linear rig: ScoreCombinations asks the generator).
struct Rigs {
  std::array<std::vector<Positions>, kMethods> shapes;
  Positions neutral;  // the face's own
  Positions Apply(int method,
                  const std::vector<std::pair<int, float>>& w) const {
    const std::vector<Positions>& s = shapes[method];
    const Positions& base =
        method == kOnNeutral || method >= kIctOffset ? neutral : s[0];
    // Combination shape j is class j + 1.
    std::vector<std::pair<int, float>> cls;
    for (const auto& [j, x] : w) cls.emplace_back(j + 1, x);
    return ApplyRigWeights(base, s[0], s, cls);
  }
};

// The subject with the population's expression style: intensity 1 (the
// log-normal's median), no asymmetry.
SubjectParams PopulationStyle(const SubjectParams& p) {
  SubjectParams q = p;
  q.intensity = 1.0;
  q.asymmetry = 0.0;
  return q;
}

absl::StatusOr<Rigs> MakeRigs(const RigEvaluation& e, int subject) {
  const Dataset& ds = e.dataset;
  const IctModel& ict = e.synth->model();
  Rigs r;
  r.neutral = ds.samples[ds.Find(subject, 0)].positions;
  GenerateRigRequest request;
  request.face = r.neutral;
  ASSIGN_OR_RETURN(r.shapes[kDelivered], e.model->GenerateRig(request));
  request.class_support = false;
  ASSIGN_OR_RETURN(r.shapes[kNoSupport], e.model->GenerateRig(request));
  const std::vector<Positions>& rig = r.shapes[kDelivered];
  ASSIGN_OR_RETURN(
      const DeformationTransfer dt,
      DeformationTransfer::Create(Mesh{r.neutral, ict.neutral.triangles}));
  for (int m : {kOnNeutral, kIctOffset, kIctDt, kFloor}) {
    r.shapes[m].push_back(r.neutral);
  }
  const SubjectParams face = e.synth->DrawSubject(subject);
  const SubjectParams population = PopulationStyle(face);
  for (size_t k = 1; k < rig.size(); ++k) {
    const Positions delta = rig[k] - rig[0];
    r.shapes[kOnNeutral].push_back(r.neutral + delta);
    const Positions& e_k = ict.blendshapes[k - 1];
    r.shapes[kIctOffset].push_back(r.neutral + e_k);
    ASSIGN_OR_RETURN(Positions moved, dt.Transfer(ict.neutral.positions,
                                                  ict.neutral.positions + e_k));
    r.shapes[kIctDt].push_back(std::move(moved));
    r.shapes[kFloor].push_back(
        e.synth->Expression(face, population, static_cast<int>(k)));
  }
  return r;
}

// The combinations' errors for one subject (those i with i % n == slot).
absl::Status ScoreCombinations(const RigEvaluation& e, const Rigs& rigs,
                               const SubjectParams& p,
                               const std::vector<WeightCombination>& combos,
                               int slot, int n, float support_mm,
                               SubjectScores* out) {
  const IctModel& ict = e.synth->model();
  const Positions clean = e.synth->Identity(p);
  for (size_t i = static_cast<size_t>(slot); i < combos.size(); i += n) {
    std::vector<float> w(ict.blendshapes.size(), 0.0f);
    for (const auto& [j, x] : combos[i].weights) w[j] = x;
    ASSIGN_OR_RETURN(const Positions truth, e.synth->Blend(p, p, w));
    const std::vector<int> support = SupportOf(truth, clean, support_mm);
    std::vector<int> all(static_cast<size_t>(truth.rows()));
    for (size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
    std::array<double, kMethods> on_support{}, on_face{};
    for (int m = 0; m < kMethods; ++m) {
      Positions got;
      if (m == kFloor) {
        ASSIGN_OR_RETURN(got, e.synth->Blend(p, PopulationStyle(p), w));
      } else {
        got = rigs.Apply(m, combos[i].weights);
      }
      on_support[m] = MeanDistanceOn(got, truth, support);
      on_face[m] = MeanDistanceOn(got, truth, all);
    }
    out->combination.emplace_back(static_cast<int>(i), on_support);
    out->combination_face.emplace_back(static_cast<int>(i), on_face);
  }
  return absl::OkStatus();
}

absl::StatusOr<SubjectScores> ScoreSubject(
    const RigEvaluation& e, int subject, int slot, int n,
    const std::vector<WeightCombination>& combos, float support_mm) {
  const Dataset& ds = e.dataset;
  ASSIGN_OR_RETURN(const Rigs rigs, MakeRigs(e, subject));
  const SubjectParams p = e.synth->DrawSubject(subject);
  SubjectScores out;
  for (size_t k = 1; k < ds.expressions.size(); ++k) {
    const int i = ds.Find(subject, static_cast<int>(k));
    if (i < 0) return absl::NotFoundError("a test subject lacks a shape");
    const Positions& truth = ds.samples[i].positions;
    const std::vector<int> s = SupportOf(truth, rigs.neutral, support_mm);
    std::array<double, kMethods> err{};
    for (int m = 0; m < kMethods; ++m) {
      err[m] = MeanDistanceOn(rigs.shapes[m][k], truth, s);
    }
    out.shape.push_back(err);
    out.support.push_back(static_cast<int>(s.size()));
  }
  RETURN_IF_ERROR(
      ScoreCombinations(e, rigs, p, combos, slot, n, support_mm, &out));
  return out;
}

// Mean of each method's column over rows.
template <typename Rows>
std::array<double, kMethods> ColumnMeans(const Rows& rows) {
  std::array<double, kMethods> mean{};
  for (const auto& r : rows) {
    for (int m = 0; m < kMethods; ++m) mean[m] += r[m];
  }
  for (double& x : mean) x /= std::max<size_t>(1, rows.size());
  return mean;
}

nlohmann::json MethodsJson(const std::array<double, kMethods>& v) {
  nlohmann::json j;
  for (int m = 0; m < kMethods; ++m) j[kMethodKeys[m]] = v[m];
  return j;
}

// The scores over the scored subjects.
struct RigReport {
  std::vector<std::string> shapes;                     // ICT names, [53]
  std::vector<std::array<double, kMethods>> by_shape;  // mean over subjects
  std::vector<double> support;                         // mean vertices
  std::array<double, kMethods> overall{};              // mean over shapes
  std::array<int, kMethods> below_offset_copy{};       // shapes
  std::array<double, kMethods> combination{};          // on its support
  std::array<double, kMethods> combination_face{};     // whole face
  int combinations = 0;
  int subjects = 0;
};

RigReport Aggregate(const Dataset& ds, const std::vector<SubjectScores>& all) {
  RigReport r;
  r.subjects = static_cast<int>(all.size());
  const size_t shapes = ds.expressions.size() - 1;
  std::vector<std::array<double, kMethods>> combos, faces;
  for (size_t k = 0; k < shapes; ++k) {
    std::vector<std::array<double, kMethods>> rows;
    double support = 0;
    for (const SubjectScores& s : all) {
      rows.push_back(s.shape[k]);
      support += s.support[k];
    }
    r.shapes.push_back(ds.expressions[k + 1]);
    r.by_shape.push_back(ColumnMeans(rows));
    r.support.push_back(support / std::max<size_t>(1, all.size()));
    for (int m = 0; m < kMethods; ++m) {
      r.below_offset_copy[m] +=
          r.by_shape.back()[m] < r.by_shape.back()[kIctOffset];
    }
  }
  for (const SubjectScores& s : all) {
    for (const auto& [i, v] : s.combination) combos.push_back(v);
    for (const auto& [i, v] : s.combination_face) faces.push_back(v);
  }
  r.overall = ColumnMeans(r.by_shape);
  r.combination = ColumnMeans(combos);
  r.combination_face = ColumnMeans(faces);
  r.combinations = static_cast<int>(combos.size());
  return r;
}

std::string Markdown(const EvalRigOptions& o, const RigEvaluation& e,
                     const RigReport& r) {
  std::string md = absl::StrFormat(
      "# Rig evaluation: %s v%d\n\n%s, %d subjects (%s). Each shape is "
      "scored on its support (the vertices its true shape moves by more "
      "than %.2f mm), mean distance in mm; overall is the mean over the %d "
      "shapes.\n\nCommand: `%s`\n\n",
      e.model->name(), e.model->version(), o.data_dir, r.subjects,
      e.scored.description, o.support_mm, static_cast<int>(r.shapes.size()),
      o.command_line);
  md +=
      "| method | overall | ratio to offset copy | shapes below offset "
      "copy | combinations (support) | combinations (face) |\n"
      "| --- | --- | --- | --- | --- | --- |\n";
  for (int m = 0; m < kMethods; ++m) {
    md += absl::StrFormat(
        "| %s | %.4f | %.3fx | %d / %d | %.4f | %.4f |\n", kMethodNames[m],
        r.overall[m], r.overall[m] / r.overall[kIctOffset],
        r.below_offset_copy[m], static_cast<int>(r.shapes.size()),
        r.combination[m], r.combination_face[m]);
  }
  md += absl::StrFormat(
      "\n%d random sparse combinations (1-%d shapes, weights in [0, 1], "
      "seed %d) applied to each rig linearly, against the generator's "
      "ground truth for the same weights.\n\n| shape | ARKit | support "
      "(vertices) |",
      r.combinations, o.max_active, o.combination_seed);
  for (int m = 0; m < kMethods; ++m)
    md += absl::StrCat(" ", kMethodKeys[m], " |");
  md += "\n| --- | --- | --- |";
  for (int m = 0; m < kMethods; ++m) md += " --- |";
  md += "\n";
  for (size_t k = 0; k < r.shapes.size(); ++k) {
    md += absl::StrFormat("| %s | %s | %.0f |", r.shapes[k],
                          ArkitNameOfIct(r.shapes[k]), r.support[k]);
    for (int m = 0; m < kMethods; ++m) {
      md += absl::StrFormat(" %.4f |", r.by_shape[k][m]);
    }
    md += "\n";
  }
  return md;
}

nlohmann::json Json(const EvalRigOptions& o, const RigEvaluation& e,
                    const RigReport& r) {
  nlohmann::json j;
  j["model"] = {{"name", e.model->name()}, {"version", e.model->version()}};
  j["data"] = o.data_dir;
  j["command"] = o.command_line;
  j["split"] = SplitPartName(e.scored.part);
  j["subjects"] = r.subjects;
  j["support_mm"] = o.support_mm;
  j["methods"] = nlohmann::json::object();
  for (int m = 0; m < kMethods; ++m)
    j["methods"][kMethodKeys[m]] = kMethodNames[m];
  j["overall"] = MethodsJson(r.overall);
  for (int m = 0; m < kMethods; ++m) {
    j["shapes_below_offset_copy"][kMethodKeys[m]] = r.below_offset_copy[m];
  }
  j["combinations"] = {{"count", r.combinations},
                       {"max_active", o.max_active},
                       {"seed", o.combination_seed},
                       {"on_support", MethodsJson(r.combination)},
                       {"whole_face", MethodsJson(r.combination_face)}};
  for (size_t k = 0; k < r.shapes.size(); ++k) {
    nlohmann::json row = MethodsJson(r.by_shape[k]);
    row["arkit"] = ArkitNameOfIct(r.shapes[k]);
    row["support_vertices"] = r.support[k];
    j["per_shape"][r.shapes[k]] = row;
  }
  return j;
}

}  // namespace

absl::Status RunEvalRig(const EvalRigOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  RigEvaluation e;
  RETURN_IF_ERROR(Load(options, &e));
  const float support_mm = static_cast<float>(options.support_mm);
  const std::vector<WeightCombination> combos = DrawWeightCombinations(
      options.combinations, static_cast<int>(e.dataset.expressions.size()) - 1,
      options.max_active, options.combination_seed);
  const std::vector<int>& subjects = e.scored.subjects;
  std::vector<SubjectScores> scores;
  for (size_t i = 0; i < subjects.size(); ++i) {
    ASSIGN_OR_RETURN(
        SubjectScores s,
        ScoreSubject(e, subjects[i], static_cast<int>(i),
                     static_cast<int>(subjects.size()), combos, support_mm));
    scores.push_back(std::move(s));
  }
  const RigReport r = Aggregate(e.dataset, scores);
  std::error_code ec;
  std::filesystem::create_directories(options.report_dir, ec);
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.md",
                                      Markdown(options, e, r)));
  RETURN_IF_ERROR(WriteFileAtomically(options.report_dir + "/report.json",
                                      Json(options, e, r).dump(1)));
  for (int m = 0; m < kMethods; ++m) {
    std::cout << absl::StrFormat(
        "%-26s shapes %.4f mm (%.3fx offset copy, %d/%d below)  "
        "combinations %.4f mm\n",
        kMethodKeys[m], r.overall[m], r.overall[m] / r.overall[kIctOffset],
        r.below_offset_copy[m], static_cast<int>(r.shapes.size()),
        r.combination[m]);
  }
  std::cout << absl::StrFormat(
      "report: %s/report.md (%.1f s)\n", options.report_dir,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count());
  return absl::OkStatus();
}

}  // namespace facetune::trainer
