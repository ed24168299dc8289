// The inputs and outputs of FaceModel's operations (core/model/face_model.h).
//
// Positions are in millimetres, [V, 3] float32 each, in the template's vertex
// order; codes are float32 vectors of the model's content_dim or style_dim.
// Field names follow facetune.v1's request messages (proto/facetune/v1), so
// that an error naming a field ("contents[1]", "style.code.values", "t[2]")
// names the same field for an in-process caller and for a client of the
// service.
#ifndef FACETUNE_CORE_MODEL_MODEL_REQUESTS_H_
#define FACETUNE_CORE_MODEL_MODEL_REQUESTS_H_

#include <string>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"

namespace facetune {

// INVALID_ARGUMENT naming `field` unless 1 <= n <= kMaxBatchFaces
// (core/util/limits.h); `what` names an element ("mesh", "code", "value",
// "expression"). Every request's batch is checked with it, by FaceModel and
// by the service before it decodes a batch.
absl::Status CheckBatchSize(absl::string_view field, int64_t n,
                            absl::string_view what);
// INVALID_ARGUMENT unless a GenerateRig call's `n` expression names are at
// most kMaxRigShapes (0: every class).
absl::Status CheckRigShapes(int64_t n);

// One face's latent codes.
struct FaceCodes {
  std::vector<float> content;  // [content_dim]
  std::vector<float> style;    // [style_dim]
};

// Where a Transfer's target style comes from.
struct StyleFromMesh {
  Positions face;  // [V, 3] mm: its style code is used
};
struct StyleFromCode {
  std::vector<float> code;  // [style_dim]
};
struct StyleFromClass {
  std::string expression;  // one of FaceModel::expressions(): its mean code
};
// StyleFromChange's support threshold, measured on ict-coupled (mm;
// docs/results.md).
inline constexpr float kDefaultSupportMm = 0.2f;
// Another person's change of expression: `face` making it, `neutral` the same
// person at rest (the inputs offset copying takes). Transfer adds
// alpha * (style(face) - style(neutral)) to each content face's own style s_x
// (what the style encoder still carries of the source's identity cancels in
// the difference), translates, and keeps the source's support: each output
// vertex v moves from its content face by w_v times the translation's change,
// w_v = min(1, |face_v - neutral_v| / T) (KeepSourceSupport; T is support_mm
// or, on a noisy source, its estimated noise), so that what the source
// expression leaves still stays still on every target. Same topology means
// the same vertex is the same anatomical point. Transfer's `neutral` is not
// used.
struct StyleFromChange {
  Positions face;                        // [V, 3] mm
  Positions neutral;                     // [V, 3] mm
  float support_mm = kDefaultSupportMm;  // mm, finite, >= 0; 0: off
};
// Field names in errors: style.mesh, style.code.values, style.expression,
// style.change.{face,neutral,support_mm}.
using StyleSource =
    std::variant<StyleFromMesh, StyleFromCode, StyleFromClass, StyleFromChange>;

// The reference neutral style s_neutral of Transfer's and GenerateRig's
// alpha and of Neutralize: the model's neutral class code (the default), the
// style code of a face (typically the same person's resting face) or a code.
// Field names in errors: neutral.face, neutral.code.values.
struct NeutralFromClass {};
using NeutralSource =
    std::variant<NeutralFromClass, StyleFromMesh, StyleFromCode>;

enum class InterpolationSpace { kContent, kStyle, kBoth };

// One end of an interpolation: a face (encoded by the model) or its codes.
// Field names in errors: start.mesh, start.codes.content, start.codes.style
// (and end.*).
using FaceSource = std::variant<Positions, FaceCodes>;

struct EncodeRequest {
  std::vector<Positions> meshes;  // at least one
};

struct DecodeRequest {
  std::vector<FaceCodes> codes;  // at least one
};

// For each content face x with content c and own style s_x: its translation
// to s = s_neutral + alpha * (s_target - s_neutral) (alpha = 1: the target,
// and `neutral` is not used), or for StyleFromChange s = s_x + alpha * change.
struct TransferRequest {
  std::vector<Positions> contents;  // at least one
  StyleSource style;
  float alpha = 1.0f;  // finite; outside [0, 1] extrapolates
  NeutralSource neutral = NeutralFromClass{};
};

// Whether Transfer uses r.neutral: to scale a target style (alpha != 1); a
// change of style (StyleFromChange) scales itself.
inline bool UsesNeutral(const TransferRequest& r) {
  return r.alpha != 1.0f && !std::holds_alternative<StyleFromChange>(r.style);
}

// The translated faces and the codes that made them, one entry per content
// face (its content code, the style code it was translated to).
struct TransferResult {
  std::vector<Positions> faces;
  std::vector<FaceCodes> codes;
};

// Each face translated to s_neutral.
struct NeutralizeRequest {
  std::vector<Positions> meshes;  // at least one
  NeutralSource neutral = NeutralFromClass{};
};

// One face per t: the codes (1 - t) start + t end in `space` (the other space
// keeps start's code), decoded.
struct InterpolateRequest {
  FaceSource start;
  FaceSource end;
  std::vector<float> t;  // at least one, finite; outside [0, 1] extrapolates
  InterpolationSpace space = InterpolationSpace::kBoth;
};

// A blendshape rig of `face`: for each class of `expressions` (empty: every
// class, in FaceModel::expressions() order) its translation to
// s_neutral + alpha * (class_code - s_neutral).
struct GenerateRigRequest {
  Positions face;
  std::vector<std::string> expressions = {};  // empty: every class
  float alpha = 1.0f;                         // finite
  NeutralSource neutral = NeutralFromClass{};
  // Keep each class's support when the bundle has one (FaceModel::
  // GenerateRig); false: the network's shapes as they are.
  bool class_support = true;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_MODEL_REQUESTS_H_
