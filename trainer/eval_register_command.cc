#include "trainer/eval_register_command.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/data/face_registration.h"
#include "core/data/ict_synth.h"
#include "core/data/user_head_benchmark.h"
#include "core/data/user_mesh.h"
#include "core/eval/deformation_transfer.h"
#include "core/eval/rig_metrics.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/topology/similarity.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/eval_split.h"

namespace facetune::trainer {
namespace {

struct Variant {
  const char* name;
  int subdivisions;
  int64_t target_vertices;  // 0: no decimation
};
constexpr std::array<Variant, 6> kVariants = {{
    {"template triangulation", 0, 0},
    {"decimated to 30%", 0, 2012},
    {"remeshed ~3k", 1, 3000},
    {"remeshed ~10k", 1, 10000},
    {"remeshed ~30k", 2, 30000},
    {"subdivided twice", 2, 0},
}};

// The rigs compared: on the head through the registration, and on the
// original topology.
enum Method {
  kRigHead,
  kRigTemplate,
  kDeltasHead,
  kDeltasTemplate,
  kOffsetHead,
  kDtHead,
  kOffsetTemplate,
  kTransferHead,
  kTransferTemplate,
  kMethods
};
constexpr std::array<const char*, kMethods> kMethodKeys = {
    "rig_on_head",
    "rig_on_template",
    "rig_deltas_on_head",
    "rig_deltas_on_template",
    "ict_offset_copy_on_head",
    "ict_deformation_transfer_on_head",
    "ict_offset_copy_on_template",
    "transfer_on_head",
    "transfer_on_template"};
constexpr std::array<const char*, kMethods> kMethodNames = {
    "model rig (as generated: its neutral reconstruction + deltas) on the "
    "registered face, carried to the head",
    "the same on the original topology (the true face)",
    "the model rig's deltas (shape - its neutral) carried onto the head's "
    "own mesh",
    "the model rig's deltas on the true face, original topology",
    "ICT's shapes offset-copied through the correspondence",
    "ICT's shapes deformation-transferred onto the registered face, carried",
    "ICT's shapes offset-copied on the original topology",
    "Transfer to the registered face with the style of ICT's own shape "
    "mesh (another person's expression), carried to the head",
    "the same Transfer to the true face, original topology"};

struct Loaded {
  BundleContents bundle;
  std::shared_ptr<const FaceModel> model;
  Dataset dataset;
  IctModel ict;
  EvalSplit scored;
};

absl::Status Load(const EvalRegisterOptions& o, Loaded* l) {
  ASSIGN_OR_RETURN(l->bundle, ReadBundle(o.model_path));
  ASSIGN_OR_RETURN(l->model, FaceModel::Create(l->bundle));
  ASSIGN_OR_RETURN(l->dataset,
                   LoadDatasetForBundle(l->bundle, o.data_dir, o.threads));
  ASSIGN_OR_RETURN(l->ict, LoadIctModel(o.ict_dir, o.threads));
  if (l->model->template_mesh().triangles != l->ict.neutral.triangles ||
      l->dataset.expressions.size() != l->ict.blendshapes.size() + 1) {
    return absl::InvalidArgumentError(
        "eval-register needs a bundle and a dataset of ICT's template and "
        "its 53 shapes (synth --expressions ict)");
  }
  EvalSplitRequest request;
  request.part = o.part;
  ASSIGN_OR_RETURN(l->scored,
                   ResolveEvalSplit(l->bundle.split, l->dataset, request));
  std::cout << "split: " << l->scored.description << "\n";
  return absl::OkStatus();
}

// One subject's face with its detail, its true shapes and the model's rig
// on the original topology.
struct Subject {
  Positions face;                // neutral + detail
  std::vector<Positions> truth;  // [54]: index 0 the face
  std::vector<Positions> rig;    // GenerateRig(face), [54]
};

absl::StatusOr<Subject> MakeSubject(const Loaded& l, int subject,
                                    double detail_mm) {
  const Dataset& ds = l.dataset;
  const Triangles& tri = l.ict.neutral.triangles;
  Subject s;
  const Positions& neutral = ds.samples[ds.Find(subject, 0)].positions;
  const Positions detail =
      SmoothDetail(Mesh{neutral, tri}, detail_mm, 12, 1000 + subject);
  for (size_t k = 0; k < ds.expressions.size(); ++k) {
    const int i = ds.Find(subject, static_cast<int>(k));
    if (i < 0) return absl::NotFoundError("a scored subject lacks a shape");
    s.truth.push_back(ds.samples[i].positions + detail);
  }
  s.face = s.truth[0];
  GenerateRigRequest request;
  request.face = s.face;
  ASSIGN_OR_RETURN(s.rig, l.model->GenerateRig(request));
  return s;
}

struct HeadScores {
  bool refused = false;  // the registration refused the head (a Mean: count)
  int refusals = 0;
  int64_t vertices = 0;
  double reg_mean = 0, reg_p95 = 0, residual = 0, inliers = 0, prior = 0;
  // The registration error left after the similarity that best maps the
  // registered face onto the true one: its shape part, without pose.
  double reg_shape = 0;
  double t_align = 0, t_identity = 0, t_nicp = 0;
  std::array<double, kMethods> rig{};  // mean over shapes, mm on support
};

// The mean error of the uncropped vertices of `registered` after the
// similarity that fits them best to `truth` (template frame), mm; -1 when
// the fit fails.
double ShapeError(const UserHead& head, const Positions& registered,
                  const Positions& truth) {
  std::vector<int64_t> kept;
  for (int64_t i = 0; i < truth.rows(); ++i) {
    if (!head.cropped[i]) kept.push_back(i);
  }
  Eigen::MatrixX3d from(kept.size(), 3), to(kept.size(), 3);
  for (size_t k = 0; k < kept.size(); ++k) {
    from.row(k) = registered.row(kept[k]).cast<double>();
    to.row(k) = truth.row(kept[k]).cast<double>();
  }
  const absl::StatusOr<Similarity> fit = FitSimilarity(from, to);
  if (!fit.ok()) return -1;
  double sum = 0;
  for (size_t k = 0; k < kept.size(); ++k) {
    sum += (fit->Apply(Eigen::Vector3d(from.row(k).transpose())) -
            Eigen::Vector3d(to.row(k).transpose()))
               .norm();
  }
  return sum / std::max<size_t>(1, kept.size());
}

// Registration error of each uncropped template vertex, in the user's
// frame, mm.
void ScoreRegistration(const UserHead& head, const Registration& r,
                       const Positions& face, HeadScores* out) {
  std::vector<double> err;
  for (int64_t i = 0; i < face.rows(); ++i) {
    if (head.cropped[i]) continue;
    const Eigen::Vector3d est = r.to_user.Apply(
        Eigen::Vector3d(r.face.row(i).transpose().cast<double>()));
    const Eigen::Vector3d truth = head.to_user.Apply(
        Eigen::Vector3d(face.row(i).transpose().cast<double>()));
    err.push_back((est - truth).norm() / head.to_user.scale);
  }
  std::sort(err.begin(), err.end());
  double sum = 0;
  for (const double e : err) sum += e;
  out->reg_mean = sum / std::max<size_t>(1, err.size());
  out->reg_p95 = err.empty() ? 0 : err[err.size() * 95 / 100];
  out->reg_shape = ShapeError(head, r.face, face);
}

// Mean |a_j - b_j| over `support`, in template mm.
double HeadError(const Positions& a, const Positions& b,
                 const std::vector<int>& support, double scale) {
  return MeanDistanceOn(a, b, support) / scale;
}

absl::Status ScoreRigs(const Loaded& l, const Subject& s, const UserHead& head,
                       const Registration& r, HeadScores* out) {
  const Triangles& tri = l.ict.neutral.triangles;
  const Positions& ict_neutral = l.ict.neutral.positions;
  GenerateRigRequest request;
  request.face = r.face;
  ASSIGN_OR_RETURN(const std::vector<Positions> rig,
                   l.model->GenerateRig(request));
  ASSIGN_OR_RETURN(const DeformationTransfer dt,
                   DeformationTransfer::Create(Mesh{r.face, tri}));
  const double scale = head.to_user.scale;
  const auto carry = [&](const Positions& before,
                         const Positions& after) -> absl::StatusOr<Positions> {
    ASSIGN_OR_RETURN(CarriedMesh c,
                     CarryToUserMesh(head.mesh, r, tri, before, after));
    return std::move(c.positions);
  };
  const size_t shapes = s.truth.size() - 1;
  for (size_t k = 1; k <= shapes; ++k) {
    const Positions truth = OnUserHead(head, s.truth[k]);
    std::vector<int> support;
    for (int64_t j = 0; j < truth.rows(); ++j) {
      if (!head.on_template[j].empty() &&
          (truth.row(j) - head.mesh.positions.row(j)).norm() / scale >
              kRigSupportMm) {
        support.push_back(static_cast<int>(j));
      }
    }
    const Positions ict_shape = ict_neutral + l.ict.blendshapes[k - 1];
    ASSIGN_OR_RETURN(const Positions on_head, carry(r.face, rig[k]));
    ASSIGN_OR_RETURN(const Positions deltas, carry(rig[0], rig[k]));
    ASSIGN_OR_RETURN(const Positions offset, carry(ict_neutral, ict_shape));
    ASSIGN_OR_RETURN(const Positions moved,
                     dt.Transfer(ict_neutral, ict_shape));
    ASSIGN_OR_RETURN(const Positions dt_head, carry(r.face, moved));
    const std::vector<int> template_support =
        SupportOf(s.truth[k], s.face, kRigSupportMm);
    ASSIGN_OR_RETURN(const TransferResult transfer,
                     l.model->Transfer(TransferRequest{
                         {r.face, s.face}, StyleFromMesh{ict_shape}}));
    ASSIGN_OR_RETURN(const Positions transfer_head,
                     carry(r.face, transfer.faces[0]));
    out->rig[kTransferHead] += HeadError(transfer_head, truth, support, scale);
    out->rig[kTransferTemplate] +=
        MeanDistanceOn(transfer.faces[1], s.truth[k], template_support);
    out->rig[kRigHead] += HeadError(on_head, truth, support, scale);
    out->rig[kDeltasHead] += HeadError(deltas, truth, support, scale);
    out->rig[kDeltasTemplate] += MeanDistanceOn(s.face + (s.rig[k] - s.rig[0]),
                                                s.truth[k], template_support);
    out->rig[kOffsetHead] += HeadError(offset, truth, support, scale);
    out->rig[kDtHead] += HeadError(dt_head, truth, support, scale);
    out->rig[kRigTemplate] +=
        MeanDistanceOn(s.rig[k], s.truth[k], template_support);
    out->rig[kOffsetTemplate] += MeanDistanceOn(
        s.face + l.ict.blendshapes[k - 1], s.truth[k], template_support);
  }
  for (double& x : out->rig) x /= static_cast<double>(shapes);
  return absl::OkStatus();
}

// The head's true positions of ICT's 68 landmarks, user frame ([68, 3];
// NaN rows for landmarks the model lacks).
Eigen::MatrixX3d TrueLandmarks(const IctModel& ict, const UserHead& head,
                               const Positions& face) {
  Eigen::MatrixX3d out(ict.landmarks.size(), 3);
  for (size_t k = 0; k < ict.landmarks.size(); ++k) {
    const int v = ict.landmarks[k];
    if (v < 0) {
      out.row(k).setConstant(std::nan(""));
      continue;
    }
    out.row(k) =
        head.to_user
            .Apply(Eigen::Vector3d(face.row(v).transpose().cast<double>()))
            .transpose();
  }
  return out;
}

absl::StatusOr<HeadScores> ScoreHead(const Loaded& l, const Subject& s,
                                     const Variant& v, uint64_t seed,
                                     const EvalRegisterOptions& eval,
                                     const RegistrationOptions& reg_options) {
  UserHeadOptions o;
  o.crop_mm = eval.crop_mm;
  o.back_of_head = eval.back_of_head;
  o.eyeballs = eval.eyeballs;
  o.subdivisions = v.subdivisions;
  o.target_vertices = v.target_vertices;
  o.seed = seed;
  ASSIGN_OR_RETURN(
      const UserHead head,
      MakeUserHead(s.face, l.ict.neutral.triangles, l.ict.landmarks, o));
  RegistrationOptions options = reg_options;
  if (eval.landmarks) options.landmarks = TrueLandmarks(l.ict, head, s.face);
  absl::StatusOr<Registration> registered =
      RegisterFace(l.ict, head.mesh, options);
  HeadScores out;
  out.vertices = head.mesh.num_vertices();
  if (registered.status().code() == absl::StatusCode::kFailedPrecondition) {
    std::cout << "refused: " << registered.status().message() << "\n";
    out.refused = true;
    return out;
  }
  RETURN_IF_ERROR(registered.status());
  const Registration& r = *registered;
  out.residual = r.residual_mean_mm;
  out.inliers = r.inlier_fraction;
  out.prior = r.prior_residual_mm;
  out.t_align = r.seconds_alignment;
  out.t_identity = r.seconds_identity;
  out.t_nicp = r.seconds_nicp;
  ScoreRegistration(head, r, s.face, &out);
  RETURN_IF_ERROR(ScoreRigs(l, s, head, r, &out));
  return out;
}

// The mean of the heads the registration accepted, with the refusals.
HeadScores Mean(const std::vector<HeadScores>& rows) {
  HeadScores m;
  size_t accepted = 0;
  for (const HeadScores& h : rows) {
    if (h.refused) {
      ++m.refusals;
      continue;
    }
    ++accepted;
    m.vertices += h.vertices;
    m.reg_mean += h.reg_mean;
    m.reg_p95 += h.reg_p95;
    m.reg_shape += h.reg_shape;
    m.residual += h.residual;
    m.inliers += h.inliers;
    m.t_align += h.t_align;
    m.t_identity += h.t_identity;
    m.t_nicp += h.t_nicp;
    for (int k = 0; k < kMethods; ++k) m.rig[k] += h.rig[k];
  }
  const double n = std::max<size_t>(1, accepted);
  m.vertices = static_cast<int64_t>(m.vertices / n);
  for (double* x : {&m.reg_mean, &m.reg_p95, &m.reg_shape, &m.residual,
                    &m.inliers, &m.t_align, &m.t_identity, &m.t_nicp}) {
    *x /= n;
  }
  for (double& x : m.rig) x /= n;
  return m;
}

std::string Markdown(const EvalRegisterOptions& o, const Loaded& l,
                     const std::vector<int>& variants,
                     const std::vector<HeadScores>& rows, int subjects) {
  std::string md = absl::StrFormat(
      "# Registration benchmark: %s v%d\n\n%d subjects (%s) of %s, each "
      "with %.1f mm of smooth detail beyond the identity model, rebuilt as "
      "heads (cropped forehead, back of the head, eyeballs, shuffled, in "
      "metres, turned); a prior of %d identity modes. Errors in mm; rig "
      "errors are the mean over the 53 shapes, each on its support (> %.1f "
      "mm of true motion), on the head's face vertices.\n\nCommand: `%s`\n\n",
      l.model->name(), l.model->version(), subjects, l.scored.description,
      o.data_dir, o.detail_mm, o.registration.identity_modes, kRigSupportMm,
      o.command_line);
  md +=
      "| head | vertices | refused | registration mean | p95 | without pose "
      "| alignment s "
      "| identity s | NICP s | rig on head | on template | ratio | deltas "
      "on head | on template | offset copy on head | DT on head | transfer "
      "on head | on template |\n| --- | --- | --- | --- | --- | --- | --- | "
      "--- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const HeadScores& h = rows[i];
    md += absl::StrFormat(
        "| %s | %d | %d / %d | %.3f | %.3f | %.3f | %.2f | %.2f | %.2f | %.4f "
        "| "
        "%.4f | %.3fx | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f |\n",
        kVariants[variants[i]].name, h.vertices, h.refusals, subjects,
        h.reg_mean, h.reg_p95, h.reg_shape, h.t_align, h.t_identity, h.t_nicp,
        h.rig[kRigHead], h.rig[kRigTemplate],
        h.rig[kRigHead] / h.rig[kRigTemplate], h.rig[kDeltasHead],
        h.rig[kDeltasTemplate], h.rig[kOffsetHead], h.rig[kDtHead],
        h.rig[kTransferHead], h.rig[kTransferTemplate]);
  }
  md += "\nMethods:\n\n";
  for (int m = 0; m < kMethods; ++m) {
    md += absl::StrFormat("- `%s`: %s\n", kMethodKeys[m], kMethodNames[m]);
  }
  return md;
}

nlohmann::json Json(const EvalRegisterOptions& o,
                    const std::vector<int>& variants,
                    const std::vector<HeadScores>& rows) {
  nlohmann::json j;
  j["command"] = o.command_line;
  j["detail_mm"] = o.detail_mm;
  j["identity_modes"] = o.registration.identity_modes;
  for (size_t i = 0; i < rows.size(); ++i) {
    const HeadScores& h = rows[i];
    nlohmann::json row = {{"head", kVariants[variants[i]].name},
                          {"vertices", h.vertices},
                          {"refused", h.refusals},
                          {"registration_mean_mm", h.reg_mean},
                          {"registration_p95_mm", h.reg_p95},
                          {"registration_shape_mm", h.reg_shape},
                          {"fit_residual_mm", h.residual},
                          {"inlier_fraction", h.inliers},
                          {"seconds",
                           {{"alignment", h.t_align},
                            {"identity", h.t_identity},
                            {"nicp", h.t_nicp}}}};
    for (int m = 0; m < kMethods; ++m) row["rig"][kMethodKeys[m]] = h.rig[m];
    j["heads"].push_back(row);
  }
  return j;
}

}  // namespace

std::vector<std::string> RegisterBenchmarkVariants() {
  std::vector<std::string> names;
  for (const Variant& v : kVariants) names.push_back(v.name);
  return names;
}

absl::Status RunEvalRegister(const EvalRegisterOptions& o) {
  Loaded l;
  RETURN_IF_ERROR(Load(o, &l));
  std::vector<int> variants = o.variants;
  if (variants.empty()) {
    for (size_t i = 0; i < kVariants.size(); ++i) variants.push_back(i);
  }
  for (const int v : variants) {
    if (v < 0 || v >= static_cast<int>(kVariants.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat("--variants: no head variant ", v));
    }
  }
  const RegistrationOptions& reg_options = o.registration;
  const int n = std::min<int>(o.subjects, l.scored.subjects.size());
  std::vector<std::vector<HeadScores>> by_variant(variants.size());
  for (int s = 0; s < n; ++s) {
    const int subject = l.scored.subjects[s];
    ASSIGN_OR_RETURN(const Subject face, MakeSubject(l, subject, o.detail_mm));
    for (size_t v = 0; v < variants.size(); ++v) {
      ASSIGN_OR_RETURN(HeadScores h,
                       ScoreHead(l, face, kVariants[variants[v]],
                                 17 * subject + v, o, reg_options));
      if (h.refused) {
        by_variant[v].push_back(h);
        continue;
      }
      std::cout << absl::StrFormat(
          "subject %d, %s (%d vertices): registration %.3f mm mean, %.3f "
          "p95, %.3f without pose, %.2f s (prior residual %.3f mm, inliers "
          "%.3f); rig %.4f mm on the head, %.4f on the template\n",
          subject, kVariants[variants[v]].name, h.vertices, h.reg_mean,
          h.reg_p95, h.reg_shape, h.t_align + h.t_identity + h.t_nicp, h.prior,
          h.inliers, h.rig[kRigHead], h.rig[kRigTemplate]);
      by_variant[v].push_back(h);
    }
  }
  std::vector<HeadScores> rows;
  for (const auto& v : by_variant) rows.push_back(Mean(v));
  std::error_code ec;
  std::filesystem::create_directories(o.report_dir, ec);
  RETURN_IF_ERROR(WriteFileAtomically(o.report_dir + "/report.md",
                                      Markdown(o, l, variants, rows, n)));
  return WriteFileAtomically(o.report_dir + "/report.json",
                             Json(o, variants, rows).dump(1));
}

}  // namespace facetune::trainer
