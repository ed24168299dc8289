#include "core/data/ict_synth.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/ict_geometry.h"
#include "core/data/ict_law_b.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/util/file.h"
#include "core/util/parallel.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace fs = std::filesystem;
namespace {

constexpr int kIdentityModes = 100;
constexpr int kPivotModes = 10;  // identity coefficients that move the pivot
constexpr int kChinLandmark = 8;
constexpr int kSubnasaleLandmark = 33;

}  // namespace

absl::StatusOr<CouplingLaw> ParseCouplingLaw(const std::string& name) {
  for (CouplingLaw law :
       {CouplingLaw::kIctCoupled, CouplingLaw::kIctCoupledB}) {
    if (name == CouplingLawName(law)) return law;
  }
  return absl::InvalidArgumentError(absl::StrCat(
      "unknown coupling law \"", name, "\" (ict-coupled, ict-coupled-b)"));
}

std::string CouplingLawName(CouplingLaw law) {
  return law == CouplingLaw::kIctCoupledB ? "ict-coupled-b" : "ict-coupled";
}

ScanNoiseOptions IctScanNoise(const SynthOptions& options) {
  ScanNoiseOptions n;
  n.sigma_mm = options.noise_mm;
  n.field_mm = 2.0 * options.noise_mm;
  return n;
}

absl::StatusOr<IctModel> LoadIctModel(const std::string& dir, int threads) {
  IctModel model;
  ASSIGN_OR_RETURN(model.neutral, ReadMesh(dir + "/neutral.obj"));
  std::vector<std::string> expression_files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir + "/expression", ec)) {
    if (e.path().extension() == ".obj") {
      expression_files.push_back(e.path().stem().string());
    }
  }
  if (ec || expression_files.empty()) {
    return absl::NotFoundError(absl::StrCat("no expression/*.obj under ", dir));
  }
  std::sort(expression_files.begin(), expression_files.end());
  std::vector<std::string> paths;
  for (int i = 0; i < kIdentityModes; ++i) {
    paths.push_back(absl::StrFormat("%s/identity/identity%03d.obj", dir, i));
  }
  for (const std::string& name : expression_files) {
    paths.push_back(absl::StrCat(dir, "/expression/", name, ".obj"));
  }
  std::vector<absl::StatusOr<Mesh>> meshes(paths.size());
  ParallelFor(static_cast<int64_t>(paths.size()), threads,
              [&](int64_t i) { meshes[i] = ReadMesh(paths[i]); });
  for (size_t i = 0; i < paths.size(); ++i) {
    if (!meshes[i].ok()) return meshes[i].status();
    if (absl::Status s = CheckSameTopology(*meshes[i], model.neutral);
        !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(paths[i], ": ", s.message()));
    }
    Positions offset = meshes[i]->positions - model.neutral.positions;
    if (i < kIdentityModes) {
      model.identity_modes.push_back(std::move(offset));
    } else {
      model.blendshapes.push_back(std::move(offset));
    }
  }
  model.blendshape_names = expression_files;
  std::ifstream lm(dir + "/landmarks68.txt");
  std::string line;
  while (std::getline(lm, line)) {
    if (line.empty() || line[0] == '#') continue;
    model.landmarks.push_back(std::stoi(line));
  }
  if (model.landmarks.size() != 68) {
    return absl::InvalidArgumentError(
        absl::StrCat(dir, "/landmarks68.txt: expected 68 indices, read ",
                     model.landmarks.size()));
  }
  return model;
}

std::vector<ExpressionRecipe> FaceScapeRecipes() {
  return {
      {"neutral", {}},
      {"smile",
       {{"mouthSmile_L", 1},
        {"mouthSmile_R", 1},
        {"cheekSquint_L", 0.5f},
        {"cheekSquint_R", 0.5f}}},
      {"mouth_stretch",
       {{"jawOpen", 0.6f}, {"mouthStretch_L", 1}, {"mouthStretch_R", 1}}},
      {"anger",
       {{"browDown_L", 1},
        {"browDown_R", 1},
        {"noseSneer_L", 0.7f},
        {"noseSneer_R", 0.7f},
        {"mouthPress_L", 0.6f},
        {"mouthPress_R", 0.6f},
        {"eyeSquint_L", 0.5f},
        {"eyeSquint_R", 0.5f}}},
      {"jaw_left", {{"jawLeft", 1}, {"jawOpen", 0.1f}}},
      {"jaw_right", {{"jawRight", 1}, {"jawOpen", 0.1f}}},
      {"jaw_forward", {{"jawForward", 1}}},
      {"mouth_left", {{"mouthLeft", 1}}},
      {"mouth_right", {{"mouthRight", 1}}},
      {"dimpler", {{"mouthDimple_L", 1}, {"mouthDimple_R", 1}}},
      {"chin_raiser", {{"mouthShrugLower", 1}, {"mouthShrugUpper", 0.6f}}},
      {"lip_puckerer", {{"mouthPucker", 1}}},
      {"lip_funneler", {{"mouthFunnel", 1}, {"jawOpen", 0.2f}}},
      {"sadness",
       {{"mouthFrown_L", 1},
        {"mouthFrown_R", 1},
        {"browInnerUp_L", 1},
        {"browInnerUp_R", 1},
        {"mouthLowerDown_L", 0.3f},
        {"mouthLowerDown_R", 0.3f}}},
      {"lip_roll", {{"mouthRollLower", 1}, {"mouthRollUpper", 1}}},
      {"grin",
       {{"mouthSmile_L", 1},
        {"mouthSmile_R", 1},
        {"mouthUpperUp_L", 0.7f},
        {"mouthUpperUp_R", 0.7f},
        {"mouthLowerDown_L", 0.7f},
        {"mouthLowerDown_R", 0.7f},
        {"jawOpen", 0.25f}}},
      {"cheek_blowing", {{"cheekPuff_L", 1}, {"cheekPuff_R", 1}}},
      {"eye_closed", {{"eyeBlink_L", 1}, {"eyeBlink_R", 1}}},
      {"brow_raiser",
       {{"browInnerUp_L", 1},
        {"browInnerUp_R", 1},
        {"browOuterUp_L", 1},
        {"browOuterUp_R", 1},
        {"eyeWide_L", 0.4f},
        {"eyeWide_R", 0.4f}}},
      {"brow_lower",
       {{"browDown_L", 1},
        {"browDown_R", 1},
        {"eyeSquint_L", 0.3f},
        {"eyeSquint_R", 0.3f}}},
  };
}

std::vector<ExpressionRecipe> IctShapeRecipes(const IctModel& model) {
  std::vector<ExpressionRecipe> recipes = {{"neutral", {}}};
  for (const std::string& name : model.blendshape_names) {
    recipes.push_back({name, {{name, 1.0f}}});
  }
  return recipes;
}

absl::StatusOr<ExpressionSet> ParseExpressionSet(const std::string& name) {
  for (ExpressionSet set :
       {ExpressionSet::kFaceScape, ExpressionSet::kIctShapes}) {
    if (name == ExpressionSetName(set)) return set;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown expression set \"", name, "\" (facescape, ict)"));
}

std::string ExpressionSetName(ExpressionSet set) {
  return set == ExpressionSet::kIctShapes ? "ict" : "facescape";
}

namespace {

absl::Status CheckSynthInputs(const IctModel& model,
                              const SynthOptions& options) {
  if (model.identity_modes.size() != kIdentityModes) {
    return absl::InvalidArgumentError("the ICT model needs 100 identity modes");
  }
  if (options.subjects < 1) {
    return absl::InvalidArgumentError("subjects must be >= 1");
  }
  if (!(options.noise_mm >= 0 && options.noise_mm < 1e3)) {
    return absl::InvalidArgumentError("noise_mm must be in [0, 1000)");
  }
  return absl::OkStatus();
}

// The main law's pivot shift per identity coefficient, mm.
std::vector<Eigen::Vector3d> PivotBasis(const SynthOptions& options) {
  std::vector<Eigen::Vector3d> basis;
  std::mt19937_64 rng(options.seed ^ 0x6a09e667f3bcc909ull);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int i = 0; i < kPivotModes; ++i) {
    Eigen::Vector3d b(normal(rng), normal(rng), normal(rng));
    basis.push_back(b.normalized() * options.pivot_shift_mm /
                    std::sqrt(static_cast<double>(kPivotModes)));
  }
  return basis;
}

}  // namespace

absl::StatusOr<IctSynth> IctSynth::Create(IctModel model,
                                          const SynthOptions& options) {
  RETURN_IF_ERROR(CheckSynthInputs(model, options));
  IctSynth s;
  s.options_ = options;
  s.recipes_ = options.expressions == ExpressionSet::kIctShapes
                   ? IctShapeRecipes(model)
                   : FaceScapeRecipes();
  std::map<std::string, int> index;
  for (size_t i = 0; i < model.blendshape_names.size(); ++i) {
    index[model.blendshape_names[i]] = static_cast<int>(i);
  }
  const auto jaw_it = index.find("jawOpen");
  if (jaw_it == index.end()) {
    return absl::InvalidArgumentError(
        "the ICT model has no jawOpen blendshape");
  }
  s.jaw_blendshape_ = jaw_it->second;
  for (const ExpressionRecipe& r : s.recipes_) {
    std::vector<Term> terms;
    float jaw = 0;
    for (const auto& [name, w] : r.terms) {
      const auto it = index.find(name);
      if (it == index.end()) {
        return absl::InvalidArgumentError(
            absl::StrCat("recipe ", r.name, " uses unknown blendshape ", name));
      }
      if (name == "jawOpen") {
        jaw += w;
        continue;
      }
      const int side = absl::EndsWith(name, "_L")   ? -1
                       : absl::EndsWith(name, "_R") ? 1
                                                    : 0;
      terms.push_back({it->second, w, side});
    }
    s.terms_.push_back(std::move(terms));
    s.jaw_weight_.push_back(jaw);
  }
  const Mesh& n = model.neutral;
  const int64_t num_v = n.num_vertices();
  s.neighbours_ = ict::VertexNeighbours(n);
  // Jaw: mask from ICT's jawOpen, pivot behind the face at subnasale height.
  const Positions& jaw = model.blendshapes[jaw_it->second];
  const Eigen::VectorXf jaw_len = jaw.rowwise().norm();
  const float jaw_max = jaw_len.maxCoeff();
  s.jaw_mask_.resize(static_cast<size_t>(num_v));
  for (int64_t v = 0; v < num_v; ++v) s.jaw_mask_[v] = jaw_len[v] / jaw_max;
  const int sub = model.landmarks[kSubnasaleLandmark];
  const int chin = model.landmarks[kChinLandmark];
  if (sub < 0 || chin < 0) {
    return absl::InvalidArgumentError("ICT landmarks 8 and 33 are needed");
  }
  s.pivot_ =
      Eigen::Vector3d(0, n.positions(sub, 1), n.positions.col(2).minCoeff());
  const Eigen::Vector3d chin_p = n.positions.row(chin).cast<double>();
  s.theta_max_ = jaw_len[chin] / (chin_p - s.pivot_).norm();
  // Opening rotates the chin down: pick the sign that matches ICT's jawOpen.
  const Eigen::Vector3d target =
      chin_p + jaw.row(chin).cast<double>().transpose();
  const auto rotated = [&](double theta) {
    return Eigen::Vector3d(s.pivot_ +
                           Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()) *
                               (chin_p - s.pivot_));
  };
  if ((rotated(-s.theta_max_) - target).norm() <
      (rotated(s.theta_max_) - target).norm()) {
    s.theta_max_ = -s.theta_max_;
  }
  s.pivot_basis_ = PivotBasis(options);
  if (options.law == CouplingLaw::kIctCoupledB) {
    s.law_b_ = std::make_shared<const ict::LawB>(
        model, s.neighbours_, options, s.pivot_, s.theta_max_, s.jaw_mask_);
  }
  s.model_ = std::move(model);
  return s;
}

SubjectParams IctSynth::DrawSubject(int index) const {
  std::mt19937_64 rng(options_.seed * 0x9e3779b97f4a7c15ull +
                      static_cast<uint64_t>(index) + 1);
  std::normal_distribution<double> normal(0.0, 1.0);
  SubjectParams p;
  p.identity.resize(kIdentityModes);
  for (double& a : p.identity) a = options_.identity_sigma * normal(rng);
  p.intensity = std::exp(options_.intensity_sigma * normal(rng));
  p.asymmetry = options_.asymmetry_sigma * normal(rng);
  for (int i = 0; i < kPivotModes; ++i) {
    p.pivot_shift += p.identity[i] * pivot_basis_[i];
  }
  return p;
}

Positions IctSynth::Identity(const SubjectParams& subject) const {
  Positions x = model_.neutral.positions;
  for (int i = 0; i < kIdentityModes; ++i) {
    x += static_cast<float>(subject.identity[i]) * model_.identity_modes[i];
  }
  return x;
}

Positions IctSynth::Apply(const SubjectParams& shape,
                          const SubjectParams& style,
                          const std::vector<Term>& terms,
                          float jaw_weight) const {
  const Positions x = Identity(shape);
  const float jaw_w = jaw_weight * static_cast<float>(style.intensity);
  if (terms.empty() && jaw_w == 0) return x;
  // Linear part, with the subject's style weights.
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(model_.neutral.num_vertices(), 3);
  for (const Term& t : terms) {
    const double w = t.weight * style.intensity *
                     (1.0 + (t.side < 0   ? style.asymmetry
                             : t.side > 0 ? -style.asymmetry
                                          : 0.0));
    d += w * model_.blendshapes[t.blendshape].cast<double>();
  }
  if (options_.law == CouplingLaw::kIctCoupledB) {
    return law_b_->Apply(x, d, static_cast<double>(jaw_w));
  }
  return CoupledA(x, d, jaw_w, shape);
}

Positions IctSynth::Expression(const SubjectParams& shape,
                               const SubjectParams& style,
                               int expression) const {
  return Apply(shape, style, terms_[expression], jaw_weight_[expression]);
}

absl::StatusOr<Positions> IctSynth::Blend(
    const SubjectParams& shape, const SubjectParams& style,
    const std::vector<float>& weights) const {
  if (weights.size() != model_.blendshapes.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("a blend needs ", model_.blendshapes.size(),
                     " weights, got ", weights.size()));
  }
  std::vector<Term> terms;
  float jaw = 0;
  for (size_t k = 0; k < weights.size(); ++k) {
    if (weights[k] == 0) continue;
    if (static_cast<int>(k) == jaw_blendshape_) {
      jaw = weights[k];
      continue;
    }
    const std::string& name = model_.blendshape_names[k];
    const int side = absl::EndsWith(name, "_L")   ? -1
                     : absl::EndsWith(name, "_R") ? 1
                                                  : 0;
    terms.push_back({static_cast<int>(k), weights[k], side});
  }
  return Apply(shape, style, terms, jaw);
}

Positions IctSynth::CoupledA(const Positions& x, const Eigen::MatrixXd& d,
                             float jaw_w, const SubjectParams& shape) const {
  const Positions& n = model_.neutral.positions;
  const int64_t num_v = n.rows();
  // Morphology: local size ratio (smoothed) and normal rotation.
  std::vector<double> r(static_cast<size_t>(num_v)), tmp(r.size());
  for (int64_t v = 0; v < num_v; ++v) {
    double sum = 0;
    for (int u : neighbours_[v]) {
      const double l0 = (n.row(v) - n.row(u)).norm();
      sum += l0 > 1e-9 ? (x.row(v) - x.row(u)).norm() / l0 : 1.0;
    }
    r[v] = neighbours_[v].empty() ? 1.0 : sum / neighbours_[v].size();
  }
  for (int it = 0; it < options_.smoothing_iterations; ++it) {
    for (int64_t v = 0; v < num_v; ++v) {
      double sum = r[v];
      for (int u : neighbours_[v]) sum += r[u];
      tmp[v] = sum / (neighbours_[v].size() + 1);
    }
    r.swap(tmp);
  }
  // Smoothed normals: the lips and eyelids are thin, and raw normals there
  // differ between faces by more than their shape does.
  std::vector<Eigen::Vector3d> n0 =
      ict::VertexNormals(n, model_.neutral.triangles);
  std::vector<Eigen::Vector3d> n1 =
      ict::VertexNormals(x, model_.neutral.triangles);
  ict::SmoothNormals(neighbours_, options_.smoothing_iterations, &n0);
  ict::SmoothNormals(neighbours_, options_.smoothing_iterations, &n1);
  const double max_angle = options_.max_rotation_deg * M_PI / 180.0;
  // Jaw hinge about the subject's pivot.
  const Eigen::Vector3d pivot = pivot_ + shape.pivot_shift;
  Positions out(num_v, 3);
  for (int64_t v = 0; v < num_v; ++v) {
    Eigen::Vector3d p = x.row(v).cast<double>();
    if (jaw_w != 0) {
      const double theta = jaw_w * theta_max_ * jaw_mask_[v];
      p = pivot +
          Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()) * (p - pivot);
    }
    const double s = std::clamp(
        std::pow(std::max(1e-3, 1.0 + options_.scale_gain * (r[v] - 1.0)),
                 options_.scale_exponent),
        options_.min_scale, options_.max_scale);
    const Eigen::Vector3d dv = d.row(v).transpose();
    p += s * (ict::RotateOnto(n0[v], n1[v], options_.rotation_gain, max_angle) *
              dv);
    out.row(v) = p.cast<float>().transpose();
  }
  return out;
}

namespace {

// metadata.json: seed, options, recipes and every subject's parameters.
nlohmann::json Metadata(const IctSynth& synth, const Dataset& ds,
                        const std::vector<SubjectParams>& params) {
  const SynthOptions& opt = synth.options();
  nlohmann::json meta;
  meta["generator"] = "facetune ict-coupled";
  meta["format_version"] = 1;
  meta["seed"] = opt.seed;
  meta["options"] = {{"subjects", opt.subjects},
                     {"identity_sigma", opt.identity_sigma},
                     {"scale_gain", opt.scale_gain},
                     {"scale_exponent", opt.scale_exponent},
                     {"rotation_gain", opt.rotation_gain},
                     {"smoothing_iterations", opt.smoothing_iterations},
                     {"min_scale", opt.min_scale},
                     {"max_scale", opt.max_scale},
                     {"max_rotation_deg", opt.max_rotation_deg},
                     {"pivot_shift_mm", opt.pivot_shift_mm},
                     {"intensity_sigma", opt.intensity_sigma},
                     {"asymmetry_sigma", opt.asymmetry_sigma}};
  // Written only when not the defaults: the main set's metadata is unchanged.
  if (opt.law == CouplingLaw::kIctCoupledB) {
    const LawBOptions& b = opt.law_b;
    meta["law"] = CouplingLawName(opt.law);
    meta["law_b"] = {{"warp_degree", b.warp_degree},
                     {"stretch_exponent", b.stretch_exponent},
                     {"min_stretch", b.min_stretch},
                     {"max_stretch", b.max_stretch},
                     {"warp_rotation_gain", b.warp_rotation_gain},
                     {"max_warp_rotation_deg", b.max_warp_rotation_deg},
                     {"tissue_mm", b.tissue_mm},
                     {"tissue_gain", b.tissue_gain},
                     {"min_tissue_mm", b.min_tissue_mm},
                     {"max_tissue_mm", b.max_tissue_mm},
                     {"max_bulge_mm", b.max_bulge_mm},
                     {"max_thinning_mm", b.max_thinning_mm},
                     {"hinge_gain", b.hinge_gain},
                     {"axis_tilt_gain", b.axis_tilt_gain},
                     {"max_axis_tilt_deg", b.max_axis_tilt_deg}};
  }
  if (opt.expressions != ExpressionSet::kFaceScape) {
    meta["expression_set"] = ExpressionSetName(opt.expressions);
  }
  if (opt.noise_mm > 0) {
    const ScanNoiseOptions n = IctScanNoise(opt);
    meta["scan_noise"] = {{"sigma_mm", n.sigma_mm},
                          {"field_mm", n.field_mm},
                          {"wavelength_mm", n.wavelength_mm},
                          {"waves", n.waves}};
  }
  for (const ExpressionRecipe& r : synth.recipes()) {
    nlohmann::json terms = nlohmann::json::object();
    for (const auto& [name, w] : r.terms) terms[name] = w;
    meta["recipes"].push_back({{"name", r.name}, {"blendshapes", terms}});
  }
  for (int i = 0; i < opt.subjects; ++i) {
    const SubjectParams& p = params[i];
    meta["subjects"].push_back(
        {{"id", ds.subjects[i]},
         {"identity", p.identity},
         {"intensity", p.intensity},
         {"asymmetry", p.asymmetry},
         {"pivot_shift_mm",
          {p.pivot_shift.x(), p.pivot_shift.y(), p.pivot_shift.z()}}});
  }
  return meta;
}

}  // namespace

absl::StatusOr<Dataset> GenerateIctCoupled(const IctSynth& synth,
                                           const std::string& out_dir) {
  const SynthOptions& opt = synth.options();
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create ", out_dir, ": ", ec.message()));
  }
  Dataset ds;
  ds.topology = synth.model().neutral;
  for (const ExpressionRecipe& r : synth.recipes())
    ds.expressions.push_back(r.name);
  const int num_e = static_cast<int>(synth.recipes().size());
  std::vector<SubjectParams> params(static_cast<size_t>(opt.subjects));
  for (int i = 0; i < opt.subjects; ++i) {
    ds.subjects.push_back(absl::StrFormat("subject_%03d", i));
    params[i] = synth.DrawSubject(i);
  }
  ds.samples.resize(static_cast<size_t>(opt.subjects) * num_e);
  std::vector<absl::Status> status(ds.samples.size());
  ParallelFor(
      static_cast<int64_t>(ds.samples.size()), opt.threads, [&](int64_t i) {
        const int subject = static_cast<int>(i / num_e);
        const int e = static_cast<int>(i % num_e);
        FaceSample& s = ds.samples[i];
        s.subject = subject;
        s.expression = e;
        s.positions = synth.Expression(params[subject], params[subject], e);
        if (opt.noise_mm > 0) {
          AddScanNoise(IctScanNoise(opt), ScanNoiseSeed(opt.seed, subject, e),
                       &s.positions);
        }
        const fs::path dir =
            fs::path(out_dir) / ds.subjects[subject] / "models_reg";
        std::error_code dir_ec;
        fs::create_directories(dir, dir_ec);
        Mesh m{s.positions, ds.topology.triangles};
        status[i] = WriteMesh(
            (dir / absl::StrCat(e + 1, "_", ds.expressions[e], ".obj"))
                .string(),
            m);
      });
  for (const absl::Status& s : status) RETURN_IF_ERROR(s);

  const nlohmann::json meta = Metadata(synth, ds, params);
  RETURN_IF_ERROR(
      WriteFileAtomically(out_dir + "/metadata.json", meta.dump(1)));
  return ds;
}

}  // namespace facetune
