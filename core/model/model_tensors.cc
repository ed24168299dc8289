// FaceModel's tensor math: batches in and out of libtorch, normalization and
// the translation of faces to style codes (model_state.h).
#include <c10/core/InferenceMode.h>

#include <cstring>

#include "core/model/model_state.h"
#include "core/nn/face_normalization.h"

namespace facetune::internal {

at::Tensor FacesTensor(const FaceModelState& s,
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

at::Tensor Normalize(const FaceModelState& s,
                     const std::vector<const Positions*>& faces) {
  return NormalizeFaces(FacesTensor(s, faces), s.mean, s.std);
}

std::vector<const Positions*> PointersTo(const std::vector<Positions>& faces) {
  std::vector<const Positions*> p;
  p.reserve(faces.size());
  for (const Positions& f : faces) p.push_back(&f);
  return p;
}

namespace {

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

}  // namespace

std::vector<Positions> Denormalize(const FaceModelState& s,
                                   const at::Tensor& y) {
  return ToPositions(DenormalizeFaces(y, s.mean, s.std));
}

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
  for (int64_t i = 0; i < b; ++i) {
    out.emplace_back(p + i * dim, p + (i + 1) * dim);
  }
  return out;
}

std::vector<FaceCodes> ToFaceCodes(const at::Tensor& content,
                                   const at::Tensor& style) {
  std::vector<std::vector<float>> c = CodesVector(content);
  std::vector<std::vector<float>> s = CodesVector(style);
  std::vector<FaceCodes> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    out[i].content = std::move(c[i]);
    out[i].style = std::move(s[i]);
  }
  return out;
}

at::Tensor Lerp(const at::Tensor& a, const at::Tensor& b, const at::Tensor& t) {
  return a * (1 - t) + b * t;
}

namespace {

// The [1, style_dim] code of a StyleFromMesh or StyleFromCode alternative of
// `source` (a StyleSource or NeutralSource); undefined for the others.
template <typename Source>
at::Tensor FaceOrCodeStyle(const FaceModelState& s, const Source& source) {
  if (const auto* m = std::get_if<StyleFromMesh>(&source)) {
    return FaceStyle(s, m->face);
  }
  if (const auto* c = std::get_if<StyleFromCode>(&source)) {
    return CodesTensor({c->code}, s.style_dim);
  }
  return at::Tensor();
}

}  // namespace

at::Tensor FaceStyle(const FaceModelState& s, const Positions& face) {
  return s.generator->style(Normalize(s, std::vector<const Positions*>{&face}));
}

at::Tensor ChangeCode(const at::Tensor& own, const at::Tensor& to,
                      const at::Tensor& from, float alpha) {
  return (own + (to - from).mul_(alpha)).contiguous();
}

at::Tensor StyleTensor(const FaceModelState& s, const StyleSource& style,
                       int class_index) {
  const at::Tensor code = FaceOrCodeStyle(s, style);
  return code.defined() ? code : s.class_styles.narrow(0, class_index, 1);
}

at::Tensor NeutralTensor(const FaceModelState& s,
                         const NeutralSource& neutral) {
  const at::Tensor code = FaceOrCodeStyle(s, neutral);
  return code.defined() ? code : s.class_styles.narrow(0, s.neutral, 1);
}

std::pair<at::Tensor, at::Tensor> EndpointCodes(const FaceModelState& s,
                                                const FaceSource& f) {
  if (const auto* p = std::get_if<Positions>(&f)) {
    const at::Tensor x = Normalize(s, std::vector<const Positions*>{p});
    return {s.generator->content(x), s.generator->style(x)};
  }
  const FaceCodes& c = std::get<FaceCodes>(f);
  return {CodesTensor({c.content}, s.content_dim),
          CodesTensor({c.style}, s.style_dim)};
}

std::vector<Positions> Translate(const FaceModelState& s,
                                 const std::vector<const Positions*>& faces,
                                 const at::Tensor& x,
                                 const at::Tensor& face_content,
                                 const at::Tensor& code,
                                 const at::Tensor& face_style) {
  const int64_t n = code.size(0);
  if (!s.residual) {
    return Denormalize(
        s,
        s.generator->decode(
            face_content.expand({n, face_content.size(1)}).contiguous(), code));
  }
  const at::Tensor own =
      face_style.defined() ? face_style : s.generator->style(x);
  return ToPositions(AddNormalizedChange(
      FacesTensor(s, faces),
      s.generator->decode_change(face_content, code, own), s.std));
}

std::vector<Positions> DecodeInterpolated(
    const FaceModelState& s, const at::Tensor& ca, const at::Tensor& sa,
    const at::Tensor& cb, const at::Tensor& sb, const std::vector<float>& t,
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

}  // namespace facetune::internal
