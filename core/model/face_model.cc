#include "core/model/face_model.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>
#include <c10/util/Exception.h>
#include <torch/serialize.h>

#include <cmath>
#include <cstring>
#include <exception>
#include <sstream>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/model/generator_loading.h"
#include "core/nn/facetune_gan.h"
#include "core/util/status_macros.h"

namespace facetune {

using internal::Guarded;
using internal::LoadGenerator;
using internal::LoadTopology;

namespace {

// Immutable after Create(). The Generator's methods are non-const in libtorch
// but only read parameters under InferenceMode, so concurrent calls through
// the (logically const) state are safe.
struct ModelState {
  std::string name;
  int64_t version = 0;
  Mesh template_mesh;
  std::vector<std::string> expressions;
  int neutral = 0;
  int64_t content_dim = 0;
  int64_t style_dim = 0;
  bool residual = false;      // GeneratorOptions::residual
  std::string topology_name;  // "the template of model NAME vN"
  at::Tensor mean;            // [1, V, 3] float32 mm
  at::Tensor std;             // [1, V, 3] float32 mm
  at::Tensor class_styles;    // [classes, style_dim] float32
  std::shared_ptr<const NetTopology> topology;
  // mutable: libtorch's forward methods are non-const, but they only read
  // parameters (InferenceMode, eval()), so const callers may share it.
  mutable Generator generator{nullptr};
};

using State = ModelState;


absl::Status CheckFace(const State& s, const Positions& face,
                       absl::string_view label) {
  const int64_t v = s.template_mesh.num_vertices();
  if (face.rows() != v) {
    return absl::InvalidArgumentError(
        absl::StrCat(label, ": expected ", v, " vertices (", s.topology_name,
                     "), got ", face.rows()));
  }
  for (int64_t i = 0; i < face.size(); ++i) {
    if (!std::isfinite(face.data()[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          label, ": vertex ", i / 3, " has a non-finite coordinate (",
          s.topology_name, " takes finite positions in mm)"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckFaces(const State& s, const std::vector<Positions>& faces) {
  for (size_t i = 0; i < faces.size(); ++i) {
    RETURN_IF_ERROR(CheckFace(s, faces[i], absl::StrCat("face ", i)));
  }
  return absl::OkStatus();
}

absl::Status CheckCode(const std::vector<float>& code, int64_t dim,
                       absl::string_view label) {
  if (static_cast<int64_t>(code.size()) != dim) {
    return absl::InvalidArgumentError(absl::StrCat(
        label, " has ", code.size(), " values, the model's is ", dim));
  }
  for (float x : code) {
    if (!std::isfinite(x)) {
      return absl::InvalidArgumentError(
          absl::StrCat(label, " has a non-finite value"));
    }
  }
  return absl::OkStatus();
}

// The (checked) faces as one batch [B, V, 3] float32 mm.
at::Tensor FacesTensor(const State& s,
                       const std::vector<const Positions*>& faces) {
  const int64_t v = s.template_mesh.num_vertices();
  at::Tensor x =
      at::empty({static_cast<int64_t>(faces.size()), v, 3}, at::kFloat);
  float* out = x.data_ptr<float>();
  for (size_t b = 0; b < faces.size(); ++b) {
    std::memcpy(out + b * v * 3, faces[b]->data(), sizeof(float) * v * 3);
  }
  return x;
}

// Normalized batch [B, V, 3] of (checked) faces: (x - mean) / std.
at::Tensor Normalize(const State& s,
                     const std::vector<const Positions*>& faces) {
  return FacesTensor(s, faces).sub_(s.mean).div_(s.std);
}

std::vector<const Positions*> Pointers(const std::vector<Positions>& faces) {
  std::vector<const Positions*> p;
  p.reserve(faces.size());
  for (const Positions& f : faces) p.push_back(&f);
  return p;
}

// [B, V, 3] float32 mm -> B faces.
std::vector<Positions> ToPositions(const at::Tensor& t) {
  const at::Tensor mm = t.contiguous();
  const int64_t b = mm.size(0), v = mm.size(1);
  std::vector<Positions> out(static_cast<size_t>(b), Positions(v, 3));
  const float* p = mm.data_ptr<float>();
  for (int64_t i = 0; i < b; ++i) {
    std::memcpy(out[i].data(), p + i * v * 3, sizeof(float) * v * 3);
  }
  return out;
}

// De-normalizes a decoder output [B, V, 3] into positions in mm.
std::vector<Positions> Denormalize(const State& s, const at::Tensor& y) {
  return ToPositions(y.mul(s.std).add_(s.mean));
}

// The translation of input faces to style codes, in mm: `faces` (m == 1 or
// n of them, normalized `x` [m, V, 3], content codes `face_content` [m, C])
// take the styles `code` [n, S], broadcast over n when m == 1 (one face, many
// styles). Without the residual option: decode(face_content, code). With it:
// faces + decode(c, code) - decode(c, style(x)), computed as
// Generator::decode_change. `face_style` [m, S] is style(x) when the caller
// has it already (undefined: computed here). Under InferenceMode.
std::vector<Positions> Translate(const State& s,
                                 const std::vector<const Positions*>& faces,
                                 const at::Tensor& x,
                                 const at::Tensor& face_content,
                                 const at::Tensor& code,
                                 const at::Tensor& face_style = {}) {
  const int64_t n = code.size(0);
  if (!s.residual) {
    return Denormalize(
        s,
        s.generator->decode(
            face_content.expand({n, face_content.size(1)}).contiguous(), code));
  }
  const at::Tensor own =
      face_style.defined() ? face_style : s.generator->style(x);
  const at::Tensor delta =
      s.generator->decode_change(face_content, code, own).mul_(s.std);
  return ToPositions(delta.add_(FacesTensor(s, faces)));
}

// [B][dim] <-> [B, dim] float32.
at::Tensor CodesTensor(const std::vector<std::vector<float>>& codes,
                       int64_t dim) {
  at::Tensor t =
      at::empty({static_cast<int64_t>(codes.size()), dim}, at::kFloat);
  float* p = t.data_ptr<float>();
  for (size_t i = 0; i < codes.size(); ++i) {
    std::memcpy(p + i * dim, codes[i].data(), sizeof(float) * dim);
  }
  return t;
}

std::vector<std::vector<float>> CodesVector(const at::Tensor& t) {
  const at::Tensor c = t.contiguous();
  const int64_t b = c.size(0), dim = c.size(1);
  const float* p = c.data_ptr<float>();
  std::vector<std::vector<float>> out;
  out.reserve(static_cast<size_t>(b));
  for (int64_t i = 0; i < b; ++i)
    out.emplace_back(p + i * dim, p + (i + 1) * dim);
  return out;
}

// (1 - t) a + t b, exact at t = 0 and t = 1; a, b [1, D] or [D], t [T, 1].
at::Tensor Lerp(const at::Tensor& a, const at::Tensor& b, const at::Tensor& t) {
  return a * (1 - t) + b * t;
}

absl::StatusOr<int> ExpressionIndex(const State& s, const std::string& name) {
  for (size_t i = 0; i < s.expressions.size(); ++i) {
    if (s.expressions[i] == name) return static_cast<int>(i);
  }
  return absl::NotFoundError(
      absl::StrCat("unknown expression \"", name, "\"; model ", s.name, " v",
                   s.version, " has: ", absl::StrJoin(s.expressions, ", ")));
}

at::Tensor PositionsTensor(const Positions& p) {
  return at::from_blob(const_cast<float*>(p.data()), {1, p.rows(), 3},
                       at::kFloat)
      .clone();
}

// Checks a target style source; returns the class index for a class source
// and -1 otherwise.
absl::StatusOr<int> CheckStyle(const State& s, const StyleSource& style,
                               absl::string_view label) {
  if (const auto* m = std::get_if<StyleFromMesh>(&style)) {
    RETURN_IF_ERROR(CheckFace(s, m->face, absl::StrCat(label, " face")));
    return -1;
  }
  if (const auto* c = std::get_if<StyleFromCode>(&style)) {
    RETURN_IF_ERROR(
        CheckCode(c->code, s.style_dim, absl::StrCat(label, " code")));
    return -1;
  }
  if (const auto* c = std::get_if<StyleFromChange>(&style)) {
    RETURN_IF_ERROR(CheckFace(s, c->face, "source face"));
    RETURN_IF_ERROR(CheckFace(s, c->neutral, "source neutral face"));
    if (!std::isfinite(c->support_mm) || c->support_mm < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          label, " support_mm must be finite and >= 0 (0 = off), got ",
          c->support_mm));
    }
    return -1;
  }
  return ExpressionIndex(s, std::get<StyleFromClass>(style).expression);
}

absl::Status CheckNeutral(const State& s, const NeutralSource& neutral) {
  if (const auto* m = std::get_if<StyleFromMesh>(&neutral)) {
    return CheckFace(s, m->face, "neutral face");
  }
  if (const auto* c = std::get_if<StyleFromCode>(&neutral)) {
    return CheckCode(c->code, s.style_dim, "neutral code");
  }
  return absl::OkStatus();
}

// [1, style_dim] code of a checked source; under InferenceMode.
at::Tensor StyleTensor(const State& s, const StyleSource& style,
                       int class_index) {
  if (const auto* m = std::get_if<StyleFromMesh>(&style)) {
    return s.generator->style(
        Normalize(s, std::vector<const Positions*>{&m->face}));
  }
  if (const auto* c = std::get_if<StyleFromCode>(&style)) {
    return CodesTensor({c->code}, s.style_dim);
  }
  return s.class_styles.narrow(0, class_index, 1);
}

at::Tensor NeutralTensor(const State& s, const NeutralSource& neutral) {
  if (const auto* m = std::get_if<StyleFromMesh>(&neutral)) {
    return s.generator->style(
        Normalize(s, std::vector<const Positions*>{&m->face}));
  }
  if (const auto* c = std::get_if<StyleFromCode>(&neutral)) {
    return CodesTensor({c->code}, s.style_dim);
  }
  return s.class_styles.narrow(0, s.neutral, 1);
}

absl::Status CheckEndpoint(const State& s, const FaceSource& f,
                           absl::string_view label) {
  if (const auto* p = std::get_if<Positions>(&f)) {
    return CheckFace(s, *p, label);
  }
  const FaceCodes& c = std::get<FaceCodes>(f);
  RETURN_IF_ERROR(CheckCode(c.content, s.content_dim,
                            absl::StrCat(label, " content code")));
  return CheckCode(c.style, s.style_dim, absl::StrCat(label, " style code"));
}

// Content [1, C] and style [1, S] of a checked endpoint; under InferenceMode.
std::pair<at::Tensor, at::Tensor> EndpointCodes(const State& s,
                                                const FaceSource& f) {
  if (const auto* p = std::get_if<Positions>(&f)) {
    const at::Tensor x = Normalize(s, std::vector<const Positions*>{p});
    return {s.generator->content(x), s.generator->style(x)};
  }
  const FaceCodes& c = std::get<FaceCodes>(f);
  return {CodesTensor({c.content}, s.content_dim),
          CodesTensor({c.style}, s.style_dim)};
}

// Every t must be finite (t outside [0, 1] extrapolates).
absl::Status CheckInterpolationParameters(const std::vector<float>& t) {
  for (size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("interpolation parameter ", i, " is not finite"));
    }
  }
  return absl::OkStatus();
}

// Decodes (1 - t) a + t b for each t in the chosen space; the other space
// keeps a's code. ca, cb [1, C]; sa, sb [1, S]. Under InferenceMode.
std::vector<Positions> DecodeInterpolated(const State& s, const at::Tensor& ca,
                                          const at::Tensor& sa,
                                          const at::Tensor& cb,
                                          const at::Tensor& sb,
                                          const std::vector<float>& t,
                                          InterpolationSpace space) {
  const int64_t n = static_cast<int64_t>(t.size());
  const at::Tensor tt =
      at::from_blob(const_cast<float*>(t.data()), {n, 1}, at::kFloat).clone();
  const at::Tensor content = space != InterpolationSpace::kStyle
                                 ? Lerp(ca, cb, tt)
                                 : ca.expand({n, s.content_dim}).contiguous();
  const at::Tensor style = space != InterpolationSpace::kContent
                               ? Lerp(sa, sb, tt)
                               : sa.expand({n, s.style_dim}).contiguous();
  return Denormalize(s, s.generator->decode(content, style));
}

}  // namespace

struct FaceModel::State : ModelState {};

FaceModel::FaceModel(std::unique_ptr<State> state) : state_(std::move(state)) {}
FaceModel::~FaceModel() = default;

absl::StatusOr<std::shared_ptr<const FaceModel>> FaceModel::Create(
    const BundleContents& bundle) {
  RETURN_IF_ERROR(ValidateBundle(bundle));
  auto s = std::make_unique<State>();
  s->name = bundle.name;
  s->version = bundle.version;
  s->template_mesh = bundle.template_mesh;
  s->expressions = bundle.expressions;
  s->neutral = bundle.neutral_expression;
  s->content_dim = bundle.architecture.content_dim;
  s->style_dim = bundle.architecture.style_dim;
  s->residual = bundle.architecture.residual;
  s->topology_name =
      absl::StrCat("the template of model ", s->name, " v", s->version);
  ASSIGN_OR_RETURN(s->topology, LoadTopology(bundle));
  ASSIGN_OR_RETURN(s->generator, LoadGenerator(bundle, s->topology));
  s->mean = PositionsTensor(bundle.mean);
  s->std = PositionsTensor(bundle.std);
  s->class_styles = CodesTensor(bundle.class_styles, s->style_dim);
  return std::shared_ptr<const FaceModel>(new FaceModel(std::move(s)));
}

const std::string& FaceModel::name() const { return state_->name; }
int64_t FaceModel::version() const { return state_->version; }
const Mesh& FaceModel::template_mesh() const { return state_->template_mesh; }
const std::vector<std::string>& FaceModel::expressions() const {
  return state_->expressions;
}
int FaceModel::neutral_expression() const { return state_->neutral; }
int64_t FaceModel::content_dim() const { return state_->content_dim; }
int64_t FaceModel::style_dim() const { return state_->style_dim; }
bool FaceModel::residual() const { return state_->residual; }

absl::StatusOr<Codes> FaceModel::Encode(
    const std::vector<Positions>& faces) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckFaces(s, faces));
  if (faces.empty()) return Codes{};
  return Guarded(absl::StatusCode::kInternal, "Encode",
                 [&]() -> absl::StatusOr<Codes> {
                   c10::InferenceMode guard;
                   const at::Tensor x = Normalize(s, Pointers(faces));
                   Codes codes;
                   codes.content = CodesVector(s.generator->content(x));
                   codes.style = CodesVector(s.generator->style(x));
                   return codes;
                 });
}

absl::StatusOr<std::vector<Positions>> FaceModel::Decode(
    const Codes& codes) const {
  const State& s = *state_;
  if (codes.content.size() != codes.style.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat(codes.content.size(), " content codes but ",
                     codes.style.size(), " style codes"));
  }
  for (size_t i = 0; i < codes.content.size(); ++i) {
    RETURN_IF_ERROR(CheckCode(codes.content[i], s.content_dim,
                              absl::StrCat("content code ", i)));
    RETURN_IF_ERROR(
        CheckCode(codes.style[i], s.style_dim, absl::StrCat("style code ", i)));
  }
  if (codes.content.empty()) return std::vector<Positions>{};
  return Guarded(absl::StatusCode::kInternal, "Decode",
                 [&]() -> absl::StatusOr<std::vector<Positions>> {
                   c10::InferenceMode guard;
                   const at::Tensor y = s.generator->decode(
                       CodesTensor(codes.content, s.content_dim),
                       CodesTensor(codes.style, s.style_dim));
                   return Denormalize(s, y);
                 });
}

namespace {

// Transfer of a StyleFromChange (checked): s = s_x + alpha * (style(face) -
// style(neutral)) for each content face x, then the source's support.
absl::StatusOr<FacesWithCodes> TransferChange(
    const State& s, const std::vector<Positions>& content_faces,
    const StyleFromChange& change, float alpha) {
  const int64_t n = static_cast<int64_t>(content_faces.size());
  ASSIGN_OR_RETURN(
      FacesWithCodes out,
      Guarded(absl::StatusCode::kInternal, "Transfer",
              [&]() -> absl::StatusOr<FacesWithCodes> {
                c10::InferenceMode guard;
                std::vector<const Positions*> batch = Pointers(content_faces);
                batch.push_back(&change.face);
                batch.push_back(&change.neutral);
                const at::Tensor x = Normalize(s, batch);
                const at::Tensor xc = x.narrow(0, 0, n);
                const at::Tensor content = s.generator->content(xc);
                const at::Tensor styles = s.generator->style(x);  // [n + 2, S]
                const at::Tensor delta =
                    (styles.narrow(0, n, 1) - styles.narrow(0, n + 1, 1))
                        .mul_(alpha);
                const at::Tensor own = styles.narrow(0, 0, n);
                const at::Tensor code = (own + delta).contiguous();
                FacesWithCodes r;
                r.faces = Translate(s, Pointers(content_faces), xc, content,
                                    code, own);
                r.codes.content = CodesVector(content);
                r.codes.style = CodesVector(code);
                return r;
              }));
  if (change.support_mm > 0) {
    for (size_t i = 0; i < out.faces.size(); ++i) {
      out.faces[i] =
          KeepSourceSupport(content_faces[i], out.faces[i], change.face,
                            change.neutral, change.support_mm);
    }
  }
  return out;
}

}  // namespace

Positions KeepSourceSupport(const Positions& x, const Positions& y,
                            const Positions& source, const Positions& neutral,
                            float support_mm) {
  // [V] float32: how much of the translation's change each vertex keeps.
  const Eigen::ArrayXf keep =
      ((source - neutral).rowwise().norm().array() / support_mm).min(1.0f);
  return x + ((y - x).array().colwise() * keep).matrix();
}

absl::StatusOr<std::vector<Positions>> FaceModel::Transfer(
    const std::vector<Positions>& content_faces, const StyleSource& style,
    float alpha) const {
  ASSIGN_OR_RETURN(FacesWithCodes out,
                   TransferWithCodes(content_faces, style, alpha, NeutralFromClass{}));
  return std::move(out.faces);
}

absl::StatusOr<std::vector<Positions>> FaceModel::Neutralize(
    const std::vector<Positions>& faces, const Positions* neutral_face) const {
  if (neutral_face == nullptr) return Neutralize(faces, NeutralFromClass{});
  return Neutralize(faces, StyleFromMesh{*neutral_face});
}

absl::StatusOr<std::vector<Positions>> FaceModel::Interpolate(
    const Positions& a, const Positions& b, const std::vector<float>& t,
    InterpolationSpace space) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckFace(s, a, "face a"));
  RETURN_IF_ERROR(CheckFace(s, b, "face b"));
  RETURN_IF_ERROR(CheckInterpolationParameters(t));
  if (t.empty()) return std::vector<Positions>{};
  return Guarded(absl::StatusCode::kInternal, "Interpolate",
                 [&]() -> absl::StatusOr<std::vector<Positions>> {
                   c10::InferenceMode guard;
                   const at::Tensor x =
                       Normalize(s, std::vector<const Positions*>{&a, &b});
                   const at::Tensor c = s.generator->content(x);  // [2, C]
                   const at::Tensor st = s.generator->style(x);   // [2, S]
                   return DecodeInterpolated(
                       s, c.narrow(0, 0, 1), st.narrow(0, 0, 1),
                       c.narrow(0, 1, 1), st.narrow(0, 1, 1), t, space);
                 });
}

absl::StatusOr<std::vector<float>> FaceModel::ClassStyle(
    const std::string& expression) const {
  const State& s = *state_;
  ASSIGN_OR_RETURN(const int index, ExpressionIndex(s, expression));
  return CodesVector(s.class_styles.narrow(0, index, 1))[0];
}

absl::StatusOr<FacesWithCodes> FaceModel::TransferWithCodes(
    const std::vector<Positions>& content_faces, const StyleSource& style,
    float alpha, const NeutralSource& neutral) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckFaces(s, content_faces));
  if (!std::isfinite(alpha)) {
    return absl::InvalidArgumentError("alpha must be finite");
  }
  ASSIGN_OR_RETURN(const int target_class, CheckStyle(s, style, "style"));
  const auto* change = std::get_if<StyleFromChange>(&style);
  const bool use_neutral = alpha != 1.0f && change == nullptr;
  if (use_neutral) RETURN_IF_ERROR(CheckNeutral(s, neutral));
  const int64_t n = static_cast<int64_t>(content_faces.size());
  if (n == 0) return FacesWithCodes{};
  if (change != nullptr)
    return TransferChange(s, content_faces, *change, alpha);
  return Guarded(
      absl::StatusCode::kInternal, "Transfer",
      [&]() -> absl::StatusOr<FacesWithCodes> {
        c10::InferenceMode guard;
        const at::Tensor x = Normalize(s, Pointers(content_faces));
        const at::Tensor content = s.generator->content(x);
        at::Tensor code = StyleTensor(s, style, target_class);
        if (use_neutral) {
          code = Lerp(NeutralTensor(s, neutral), code,
                      at::full({1, 1}, alpha, at::kFloat));
        }
        code = code.expand({n, s.style_dim}).contiguous();
        FacesWithCodes out;
        out.faces = Translate(s, Pointers(content_faces), x, content, code);
        out.codes.content = CodesVector(content);
        out.codes.style = CodesVector(code);
        return out;
      });
}

absl::StatusOr<std::vector<Positions>> FaceModel::TransferRelative(
    const std::vector<Positions>& content_faces, const Positions& source_face,
    const Positions& source_neutral, float alpha, float support_mm) const {
  ASSIGN_OR_RETURN(FacesWithCodes out,
                   TransferWithCodes(
                       content_faces,
                       StyleFromChange{source_face, source_neutral, support_mm},
                       alpha, NeutralFromClass{}));
  return std::move(out.faces);
}

absl::StatusOr<std::vector<Positions>> FaceModel::Neutralize(
    const std::vector<Positions>& faces, const NeutralSource& neutral) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckFaces(s, faces));
  RETURN_IF_ERROR(CheckNeutral(s, neutral));
  const int64_t n = static_cast<int64_t>(faces.size());
  if (n == 0) return std::vector<Positions>{};
  return Guarded(
      absl::StatusCode::kInternal, "Neutralize",
      [&]() -> absl::StatusOr<std::vector<Positions>> {
        c10::InferenceMode guard;
        const at::Tensor x = Normalize(s, Pointers(faces));
        const at::Tensor content = s.generator->content(x);
        const at::Tensor code =
            NeutralTensor(s, neutral).expand({n, s.style_dim}).contiguous();
        return Translate(s, Pointers(faces), x, content, code);
      });
}

absl::StatusOr<std::vector<Positions>> FaceModel::Interpolate(
    const FaceSource& a, const FaceSource& b, const std::vector<float>& t,
    InterpolationSpace space) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckEndpoint(s, a, "start"));
  RETURN_IF_ERROR(CheckEndpoint(s, b, "end"));
  RETURN_IF_ERROR(CheckInterpolationParameters(t));
  if (t.empty()) return std::vector<Positions>{};
  return Guarded(absl::StatusCode::kInternal, "Interpolate",
                 [&]() -> absl::StatusOr<std::vector<Positions>> {
                   c10::InferenceMode guard;
                   const auto [ca, sa] = EndpointCodes(s, a);
                   const auto [cb, sb] = EndpointCodes(s, b);
                   return DecodeInterpolated(s, ca, sa, cb, sb, t, space);
                 });
}

absl::StatusOr<std::vector<Positions>> FaceModel::GenerateRig(
    const Positions& face, const std::vector<std::string>& expressions,
    float alpha, const NeutralSource& neutral) const {
  const State& s = *state_;
  RETURN_IF_ERROR(CheckFace(s, face, "face"));
  if (!std::isfinite(alpha)) {
    return absl::InvalidArgumentError("alpha must be finite");
  }
  std::vector<int64_t> classes;
  if (expressions.empty()) {
    for (size_t i = 0; i < s.expressions.size(); ++i) classes.push_back(i);
  } else {
    for (const std::string& e : expressions) {
      ASSIGN_OR_RETURN(const int index, ExpressionIndex(s, e));
      classes.push_back(index);
    }
  }
  const bool use_neutral = alpha != 1.0f;
  if (use_neutral) RETURN_IF_ERROR(CheckNeutral(s, neutral));
  const int64_t k = static_cast<int64_t>(classes.size());
  return Guarded(
      absl::StatusCode::kInternal, "GenerateRig",
      [&]() -> absl::StatusOr<std::vector<Positions>> {
        c10::InferenceMode guard;
        const std::vector<const Positions*> faces{&face};
        const at::Tensor x = Normalize(s, faces);
        const at::Tensor face_content = s.generator->content(x);  // [1, C]
        const at::Tensor index =
            at::from_blob(classes.data(), {k}, at::kLong).clone();
        at::Tensor code = s.class_styles.index_select(0, index);
        if (use_neutral) {
          code = Lerp(NeutralTensor(s, neutral), code,
                      at::full({1, 1}, alpha, at::kFloat));
        }
        return Translate(s, faces, x, face_content, code.contiguous());
      });
}

}  // namespace facetune
