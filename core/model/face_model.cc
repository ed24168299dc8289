#include "core/model/face_model.h"

#include <ATen/ATen.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/model/generator_loading.h"
#include "core/model/model_state.h"
#include "core/util/limits.h"
#include "core/util/status_macros.h"

namespace facetune {

using internal::CheckRequest;
using internal::FaceModelState;
using internal::Guarded;

namespace {

at::Tensor PositionsTensor(const Positions& p) {
  return at::from_blob(const_cast<float*>(p.data()), {1, p.rows(), 3},
                       at::kFloat)
      .clone();
}

// Translation of each content face to s = s_x + alpha * (style(face) -
// style(neutral)) of a checked StyleFromChange, then the source's support.
// Each role is encoded in its own batch (internal::FaceStyle).
TransferResult TransferChange(const FaceModelState& s,
                              const std::vector<Positions>& content_faces,
                              const StyleFromChange& change, float alpha) {
  const at::Tensor xc =
      internal::Normalize(s, internal::PointersTo(content_faces));
  const at::Tensor content = s.generator->content(xc);
  const at::Tensor own = s.generator->style(xc);
  const at::Tensor code =
      internal::ChangeCode(own, internal::FaceStyle(s, change.face),
                           internal::FaceStyle(s, change.neutral), alpha);
  TransferResult r;
  r.faces = internal::Translate(s, internal::PointersTo(content_faces), xc,
                                content, code, own);
  r.codes = internal::ToFaceCodes(content, code);
  if (change.support_mm > 0) {
    for (size_t i = 0; i < r.faces.size(); ++i) {
      r.faces[i] = KeepSourceSupport(content_faces[i], r.faces[i], change.face,
                                     change.neutral, change.support_mm);
    }
  }
  return r;
}

// Translation of each content face to the (scaled) target style of a checked
// request without StyleFromChange.
TransferResult TransferToStyle(const FaceModelState& s,
                               const TransferRequest& r, int target_class) {
  const int64_t n = static_cast<int64_t>(r.contents.size());
  const std::vector<const Positions*> faces = internal::PointersTo(r.contents);
  const at::Tensor x = internal::Normalize(s, faces);
  const at::Tensor content = s.generator->content(x);
  at::Tensor code = internal::StyleTensor(s, r.style, target_class);
  if (r.alpha != 1.0f) {
    code = internal::Lerp(internal::NeutralTensor(s, r.neutral), code,
                          at::full({1, 1}, r.alpha, at::kFloat));
  }
  code = code.expand({n, s.style_dim}).contiguous();
  TransferResult out;
  out.faces = internal::Translate(s, faces, x, content, code);
  out.codes = internal::ToFaceCodes(content, code);
  return out;
}

// `faces` or InvalidArgument when one is not finite: every input was finite
// (CheckRequest), but coordinates, codes, alpha or t this far from the
// model's range overflow float32 in the network. `inputs` names them.
absl::StatusOr<std::vector<Positions>> Finite(std::vector<Positions> faces,
                                              const char* inputs) {
  for (size_t i = 0; i < faces.size(); ++i) {
    if (!faces[i].allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "result ", i, " is not finite: the request's ", inputs,
          " are too far from the model's range (float32 overflow)"));
    }
  }
  return faces;
}

absl::StatusOr<std::vector<FaceCodes>> Finite(std::vector<FaceCodes> codes,
                                              const char* inputs) {
  for (size_t i = 0; i < codes.size(); ++i) {
    for (const std::vector<float>* c : {&codes[i].content, &codes[i].style}) {
      for (const float v : *c) {
        if (!std::isfinite(v)) {
          return absl::InvalidArgumentError(
              absl::StrCat("the codes of result ", i,
                           " are not finite: the request's ", inputs,
                           " are too far from the model's range (float32 "
                           "overflow)"));
        }
      }
    }
  }
  return codes;
}

absl::StatusOr<TransferResult> Finite(TransferResult r, const char* inputs) {
  ASSIGN_OR_RETURN(r.faces, Finite(std::move(r.faces), inputs));
  ASSIGN_OR_RETURN(r.codes, Finite(std::move(r.codes), inputs));
  return r;
}

}  // namespace

float SourceNoiseMm(const Eigen::ArrayXf& moved) {
  if (moved.size() == 0) return 0;
  std::vector<float> d(moved.data(), moved.data() + moved.size());
  const size_t k = static_cast<size_t>(kSupportNoiseQuantile * (d.size() - 1));
  std::nth_element(d.begin(), d.begin() + k, d.end());
  return kSupportNoiseFactor * d[k];
}

Positions KeepSourceSupport(const Positions& x, const Positions& y,
                            const Positions& source, const Positions& neutral,
                            float support_mm) {
  // [V] float32 mm: how far the source moved each vertex.
  const Eigen::ArrayXf moved = (source - neutral).rowwise().norm().array();
  const float threshold = std::max(support_mm, SourceNoiseMm(moved));
  // [V]: how much of the translation's change each vertex keeps.
  const Eigen::ArrayXf keep = (moved / threshold).min(1.0f);
  return x + ((y - x).array().colwise() * keep).matrix();
}

FaceModel::FaceModel(std::unique_ptr<const FaceModelState> state)
    : state_(std::move(state)) {}
FaceModel::~FaceModel() = default;

absl::StatusOr<std::shared_ptr<const FaceModel>> FaceModel::Create(
    const BundleContents& bundle) {
  RETURN_IF_ERROR(ValidateBundle(bundle));
  auto s = std::make_unique<FaceModelState>();
  s->name = bundle.name;
  s->version = bundle.version;
  s->template_mesh = bundle.template_mesh;
  s->expressions = bundle.expressions;
  s->neutral = bundle.neutral_expression;
  s->content_dim = bundle.architecture.content_dim;
  s->style_dim = bundle.architecture.style_dim;
  s->residual = bundle.architecture.residual;
  s->topology_name =
      absl::StrCat("the template of model '", s->name, "' version ", s->version,
                   ": ", s->template_mesh.num_vertices(), " vertices, ",
                   s->template_mesh.num_faces(), " triangles");
  for (const int64_t c : bundle.architecture.channels) {
    s->widest_channels = std::max(s->widest_channels, c);
  }
  ASSIGN_OR_RETURN(s->topology, internal::LoadTopology(bundle));
  ASSIGN_OR_RETURN(s->generator, internal::LoadGenerator(bundle, s->topology));
  s->mean = PositionsTensor(bundle.mean);
  s->std = PositionsTensor(bundle.std);
  s->class_styles = internal::CodesTensor(bundle.class_styles, s->style_dim);
  if (!bundle.class_support.empty()) {
    const int64_t v = s->template_mesh.num_vertices();
    for (size_t k = 0; k < s->expressions.size(); ++k) {
      const uint8_t* w = bundle.class_support.data() + k * v;
      s->class_support.push_back(
          Eigen::Map<const Eigen::Array<uint8_t, Eigen::Dynamic, 1>>(w, v)
              .cast<float>() /
          255.0f);
    }
  }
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
bool FaceModel::has_class_support() const {
  return !state_->class_support.empty();
}
const std::string& FaceModel::topology_name() const {
  return state_->topology_name;
}

int64_t FaceModel::BatchWorkingBytes(int64_t faces) const {
  // Per template vertex and face: the network's activations (spiral
  // gathers, convolutions, up-sampling; measured 1,160 bytes at 64 channels,
  // with a margin), and the float32 [V, 3] copies of the input, its
  // normalization, the output tensor and the output positions, plus the
  // encoded reply.
  constexpr int64_t kNetworkBytesPerVertex = 1280;  // at 64 channels
  constexpr int64_t kCopyBytesPerVertex = 5 * 12 + 8;
  const int64_t v = state_->template_mesh.num_vertices();
  const int64_t batch = std::min<int64_t>(faces, kMaxBatchFaces);
  const int64_t network = kNetworkBytesPerVertex *
                          std::max<int64_t>(64, state_->widest_channels) / 64;
  return batch * v * network + faces * v * kCopyBytesPerVertex;
}

absl::StatusOr<std::vector<FaceCodes>> FaceModel::Encode(
    const EncodeRequest& request) const {
  const FaceModelState& s = *state_;
  RETURN_IF_ERROR(CheckRequest(s, request));
  return Guarded(absl::StatusCode::kInternal, "Encode",
                 [&]() -> absl::StatusOr<std::vector<FaceCodes>> {
                   c10::InferenceMode guard;
                   const at::Tensor x = internal::Normalize(
                       s, internal::PointersTo(request.meshes));
                   return Finite(internal::ToFaceCodes(s.generator->content(x),
                                                       s.generator->style(x)),
                                 "coordinates");
                 });
}

absl::StatusOr<std::vector<Positions>> FaceModel::Decode(
    const DecodeRequest& request) const {
  const FaceModelState& s = *state_;
  RETURN_IF_ERROR(CheckRequest(s, request));
  std::vector<std::vector<float>> content, style;
  for (const FaceCodes& c : request.codes) {
    content.push_back(c.content);
    style.push_back(c.style);
  }
  return Guarded(absl::StatusCode::kInternal, "Decode",
                 [&]() -> absl::StatusOr<std::vector<Positions>> {
                   c10::InferenceMode guard;
                   const at::Tensor y = s.generator->decode(
                       internal::CodesTensor(content, s.content_dim),
                       internal::CodesTensor(style, s.style_dim));
                   return Finite(internal::Denormalize(s, y), "codes");
                 });
}

absl::StatusOr<TransferResult> FaceModel::Transfer(
    const TransferRequest& request) const {
  const FaceModelState& s = *state_;
  ASSIGN_OR_RETURN(const int target_class, CheckRequest(s, request));
  return Guarded(
      absl::StatusCode::kInternal, "Transfer",
      [&]() -> absl::StatusOr<TransferResult> {
        c10::InferenceMode guard;
        if (const auto* change = std::get_if<StyleFromChange>(&request.style)) {
          return Finite(
              TransferChange(s, request.contents, *change, request.alpha),
              "coordinates or alpha");
        }
        return Finite(TransferToStyle(s, request, target_class),
                      "coordinates, codes or alpha");
      });
}

absl::StatusOr<std::vector<Positions>> FaceModel::Neutralize(
    const NeutralizeRequest& request) const {
  const FaceModelState& s = *state_;
  RETURN_IF_ERROR(CheckRequest(s, request));
  const int64_t n = static_cast<int64_t>(request.meshes.size());
  return Guarded(
      absl::StatusCode::kInternal, "Neutralize",
      [&]() -> absl::StatusOr<std::vector<Positions>> {
        c10::InferenceMode guard;
        const std::vector<const Positions*> faces =
            internal::PointersTo(request.meshes);
        const at::Tensor x = internal::Normalize(s, faces);
        const at::Tensor content = s.generator->content(x);
        const at::Tensor code = internal::NeutralTensor(s, request.neutral)
                                    .expand({n, s.style_dim})
                                    .contiguous();
        return Finite(internal::Translate(s, faces, x, content, code),
                      "coordinates or codes");
      });
}

absl::StatusOr<std::vector<Positions>> FaceModel::Interpolate(
    const InterpolateRequest& request) const {
  const FaceModelState& s = *state_;
  RETURN_IF_ERROR(CheckRequest(s, request));
  return Guarded(
      absl::StatusCode::kInternal, "Interpolate",
      [&]() -> absl::StatusOr<std::vector<Positions>> {
        c10::InferenceMode guard;
        const auto [ca, sa] = internal::EndpointCodes(s, request.start);
        const auto [cb, sb] = internal::EndpointCodes(s, request.end);
        return Finite(internal::DecodeInterpolated(s, ca, sa, cb, sb, request.t,
                                                   request.space),
                      "coordinates, codes or t");
      });
}

namespace {

// Each shape j of class classes[j] becomes base + w_k * (shape - base), the
// base being the shape of the neutral class (classes[base_index]).
void KeepClassSupport(const FaceModelState& s,
                      const std::vector<int64_t>& classes, size_t base_index,
                      std::vector<Positions>* shapes) {
  const Positions base = (*shapes)[base_index];
  for (size_t j = 0; j < classes.size(); ++j) {
    if (j == base_index) continue;
    Positions& shape = (*shapes)[j];
    const Eigen::ArrayXf& w = s.class_support[classes[j]];
    shape = base + Positions((shape - base).array().colwise() * w);
  }
}

}  // namespace

absl::StatusOr<std::vector<Positions>> FaceModel::GenerateRig(
    const GenerateRigRequest& request) const {
  const FaceModelState& s = *state_;
  ASSIGN_OR_RETURN(std::vector<int64_t> classes, CheckRequest(s, request));
  const bool keep_support = request.class_support && !s.class_support.empty();
  const auto neutral_at = std::find(classes.begin(), classes.end(), s.neutral);
  const size_t base_index = static_cast<size_t>(neutral_at - classes.begin());
  // The support is kept from the rig's neutral: decode it when not asked.
  const bool add_neutral = keep_support && neutral_at == classes.end();
  if (add_neutral) classes.push_back(s.neutral);
  const int64_t k = static_cast<int64_t>(classes.size());
  absl::StatusOr<std::vector<Positions>> shapes = Guarded(
      absl::StatusCode::kInternal, "GenerateRig",
      [&]() -> absl::StatusOr<std::vector<Positions>> {
        c10::InferenceMode guard;
        const std::vector<const Positions*> faces{&request.face};
        const at::Tensor x = internal::Normalize(s, faces);
        const at::Tensor face_content = s.generator->content(x);  // [1, C]
        const at::Tensor index =
            at::from_blob(classes.data(), {k}, at::kLong).clone();
        at::Tensor code = s.class_styles.index_select(0, index);
        if (request.alpha != 1.0f) {
          code =
              internal::Lerp(internal::NeutralTensor(s, request.neutral), code,
                             at::full({1, 1}, request.alpha, at::kFloat));
        }
        // kMaxBatchFaces shapes at a time: the working memory of one batch.
        std::vector<Positions> shapes;
        shapes.reserve(static_cast<size_t>(k));
        for (int64_t first = 0; first < k; first += kMaxBatchFaces) {
          const int64_t n = std::min<int64_t>(kMaxBatchFaces, k - first);
          std::vector<Positions> part = internal::Translate(
              s, faces, x, face_content, code.narrow(0, first, n).contiguous());
          for (Positions& p : part) shapes.push_back(std::move(p));
        }
        return Finite(std::move(shapes), "coordinates, codes or alpha");
      });
  if (!shapes.ok() || !keep_support) return shapes;
  KeepClassSupport(s, classes, base_index, &*shapes);
  if (add_neutral) shapes->pop_back();
  return shapes;
}

absl::StatusOr<std::vector<float>> FaceModel::ClassStyle(
    const std::string& expression) const {
  const FaceModelState& s = *state_;
  ASSIGN_OR_RETURN(const int index, internal::ExpressionIndex(s, expression));
  return internal::CodesVector(s.class_styles.narrow(0, index, 1))[0];
}

}  // namespace facetune
