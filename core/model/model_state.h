// Internal to core/model: FaceModel's immutable state, the checks of its
// requests (request_checks.cc) and its tensor math (model_tensors.cc). Not a
// public API.
#ifndef FACETUNE_CORE_MODEL_MODEL_STATE_H_
#define FACETUNE_CORE_MODEL_MODEL_STATE_H_

#include <ATen/ATen.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"
#include "core/model/model_requests.h"
#include "core/nn/facetune_gan.h"

namespace facetune::internal {

// Immutable after FaceModel::Create().
struct FaceModelState {
  std::string name;
  int64_t version = 0;
  Mesh template_mesh;
  std::vector<std::string> expressions;
  int neutral = 0;
  int64_t content_dim = 0;
  int64_t style_dim = 0;
  bool residual = false;        // GeneratorOptions::residual
  std::string topology_name;    // FaceModel::topology_name()
  int64_t widest_channels = 0;  // the largest of architecture.channels
  at::Tensor mean;              // [1, V, 3] float32 mm
  at::Tensor std;               // [1, V, 3] float32 mm
  at::Tensor class_styles;      // [classes, style_dim] float32
  // GenerateRig's kept part of each class's change, [classes][V] in [0, 1]
  // (BundleContents::class_support / 255); empty: keep everything.
  std::vector<Eigen::ArrayXf> class_support;
  std::shared_ptr<const NetTopology> topology;
  // mutable: libtorch's forward methods are non-const, but they only read
  // parameters (InferenceMode, eval()), so concurrent const callers may share
  // it.
  mutable Generator generator{nullptr};
};

// ---- Checks (request_checks.cc). Each names the request's field. ----

// InvalidArgument naming `field` unless `face` has the template's vertex
// count and finite coordinates.
absl::Status CheckFace(const FaceModelState& s, const Positions& face,
                       absl::string_view field);

absl::Status CheckRequest(const FaceModelState& s, const EncodeRequest& r);
absl::Status CheckRequest(const FaceModelState& s, const DecodeRequest& r);
// The class index of a StyleFromClass target, -1 for the other styles.
absl::StatusOr<int> CheckRequest(const FaceModelState& s,
                                 const TransferRequest& r);
absl::Status CheckRequest(const FaceModelState& s, const NeutralizeRequest& r);
absl::Status CheckRequest(const FaceModelState& s, const InterpolateRequest& r);
// The class indices of r.expressions (every class when empty); NotFound for
// an unknown name.
absl::StatusOr<std::vector<int64_t>> CheckRequest(const FaceModelState& s,
                                                  const GenerateRigRequest& r);
// The class of `name`; NotFound listing the model's classes.
absl::StatusOr<int> ExpressionIndex(const FaceModelState& s,
                                    const std::string& name);

// ---- Tensor math (model_tensors.cc); inputs checked, under InferenceMode.

// The faces as one batch [B, V, 3] float32 mm.
at::Tensor FacesTensor(const FaceModelState& s,
                       const std::vector<const Positions*>& faces);
// The normalized batch [B, V, 3]: (x - mean) / std.
at::Tensor Normalize(const FaceModelState& s,
                     const std::vector<const Positions*>& faces);
std::vector<const Positions*> PointersTo(const std::vector<Positions>& faces);
// A decoder output [B, V, 3] de-normalized into B faces in mm.
std::vector<Positions> Denormalize(const FaceModelState& s,
                                   const at::Tensor& y);
// [B][dim] -> [B, dim] float32, and back.
at::Tensor CodesTensor(const std::vector<std::vector<float>>& codes,
                       int64_t dim);
std::vector<std::vector<float>> CodesVector(const at::Tensor& t);
// Content [B, C] and style [B, S] -> one FaceCodes per row.
std::vector<FaceCodes> ToFaceCodes(const at::Tensor& content,
                                   const at::Tensor& style);
// (1 - t) a + t b, exact at t = 0 and t = 1; a, b [1, D] or [D], t [T, 1].
at::Tensor Lerp(const at::Tensor& a, const at::Tensor& b, const at::Tensor& t);
// [1, style_dim] code of a target style (StyleFromMesh, StyleFromCode or
// class `class_index` for StyleFromClass).
at::Tensor StyleTensor(const FaceModelState& s, const StyleSource& style,
                       int class_index);
// [1, style_dim] style code of one face, encoded alone (a batch of one):
// every role of a Transfer (content face, target, the change's face and
// neutral) is encoded in its own batch, so a stream that encodes its
// avatar once and each frame alone computes the same bits
// (core/model/retarget_session.h).
at::Tensor FaceStyle(const FaceModelState& s, const Positions& face);
// A StyleFromChange's code: own + alpha * (to - from), own [n, S], to and
// from [1, S].
at::Tensor ChangeCode(const at::Tensor& own, const at::Tensor& to,
                      const at::Tensor& from, float alpha);
// [1, style_dim] code of a neutral reference.
at::Tensor NeutralTensor(const FaceModelState& s, const NeutralSource& neutral);
// Content [1, C] and style [1, S] of an interpolation endpoint.
std::pair<at::Tensor, at::Tensor> EndpointCodes(const FaceModelState& s,
                                                const FaceSource& f);

// The translation of input faces to style codes, in mm: `faces` (m == 1 or
// n of them, normalized `x` [m, V, 3], content codes `face_content` [m, C])
// take the styles `code` [n, S], broadcast over n when m == 1 (one face, many
// styles). Without the residual option: decode(face_content, code). With it:
// faces + decode(c, code) - decode(c, style(x)), computed as
// Generator::decode_change. `face_style` [m, S] is style(x) when the caller
// has it already (undefined: computed here).
std::vector<Positions> Translate(const FaceModelState& s,
                                 const std::vector<const Positions*>& faces,
                                 const at::Tensor& x,
                                 const at::Tensor& face_content,
                                 const at::Tensor& code,
                                 const at::Tensor& face_style = {});

// Decodes (1 - t) a + t b for each t in `space`; the other space keeps a's
// code. ca, cb [1, C]; sa, sb [1, S].
std::vector<Positions> DecodeInterpolated(
    const FaceModelState& s, const at::Tensor& ca, const at::Tensor& sa,
    const at::Tensor& cb, const at::Tensor& sb, const std::vector<float>& t,
    InterpolationSpace space);

}  // namespace facetune::internal

#endif  // FACETUNE_CORE_MODEL_MODEL_STATE_H_
