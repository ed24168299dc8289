// FaceModel: a trained FaceTuneGAN generator ready for inference, built from
// a model bundle. Immutable after Create(); share it as
// std::shared_ptr<const FaceModel> (a server swaps one pointer on reload and
// the old model dies with its last request).
//
// Every method is batched, takes and returns positions in millimetres
// ([V, 3] float32 each, the template's vertex order), normalizes with the
// bundle's statistics, runs under torch::InferenceMode, and is safe to call
// from many threads at once. Errors: InvalidArgument for a face with the
// wrong vertex count or non-finite values (the message names the expected
// topology), NotFound for an unknown expression name.
#ifndef FACETUNE_CORE_MODEL_FACE_MODEL_H_
#define FACETUNE_CORE_MODEL_FACE_MODEL_H_

#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"

namespace facetune {

// Latent codes of a batch: content [B][content_dim], style [B][style_dim].
struct Codes {
  std::vector<std::vector<float>> content;
  std::vector<std::vector<float>> style;
};

// Where a Transfer's target style comes from.
struct StyleFromMesh {
  Positions face;  // [V, 3] mm: its style code is used
};
struct StyleFromCode {
  std::vector<float> code;  // [style_dim]
};
struct StyleFromClass {
  std::string expression;  // one of expressions(): its mean style code
};
// TransferRelative's (and StyleFromChange's) support threshold, measured on
// ict-coupled (mm; docs/results.md).
inline constexpr float kDefaultSupportMm = 0.2f;
// Another person's change of expression: `face` making it, `neutral` the
// same person at rest (the inputs offset copying takes). Transfer adds
// alpha * (style(face) - style(neutral)) to each content face's own style
// (its `neutral` argument is not used) and keeps the source's support; see
// TransferRelative.
struct StyleFromChange {
  Positions face;                        // [V, 3] mm
  Positions neutral;                     // [V, 3] mm
  float support_mm = kDefaultSupportMm;  // 0: off
};
using StyleSource =
    std::variant<StyleFromMesh, StyleFromCode, StyleFromClass, StyleFromChange>;

// The support rule of StyleFromChange: x + w_v (y_v - x_v) for each vertex
// v, w_v = min(1, |source_v - neutral_v| / support_mm), i.e. the
// translation y of face x moving each vertex only as much as the source's
// change moved it. All [V, 3] mm; support_mm > 0.
Positions KeepSourceSupport(const Positions& x, const Positions& y,
                            const Positions& source, const Positions& neutral,
                            float support_mm);

enum class InterpolationSpace { kContent, kStyle, kBoth };

// The reference neutral style s_neutral of Transfer's alpha, Neutralize and
// GenerateRig: the model's neutral class code (NeutralFromClass, the
// default), the style code of a face (typically the same person's resting
// face) or a code.
struct NeutralFromClass {};
using NeutralSource =
    std::variant<NeutralFromClass, StyleFromMesh, StyleFromCode>;

// One end of an interpolation: a face (encoded by the model) or its codes.
struct FaceCodes {
  std::vector<float> content;  // [content_dim]
  std::vector<float> style;    // [style_dim]
};
using FaceSource = std::variant<Positions, FaceCodes>;

// Faces and the codes that made them (content of each input face, the final
// style code), one entry per input face.
struct FacesWithCodes {
  std::vector<Positions> faces;
  Codes codes;
};

class FaceModel {
 public:
  // Checks the bundle (ValidateBundle), decodes its hierarchy and spirals
  // and checks them against the template and the architecture, builds the
  // Generator and loads its weights, comparing every parameter's shape.
  // InvalidArgument when they do not fit together (DataLoss for corrupt
  // topology bytes). About 25 ms for the 6,706-vertex ICT template.
  static absl::StatusOr<std::shared_ptr<const FaceModel>> Create(
      const BundleContents& bundle);
  ~FaceModel();

  const std::string& name() const;
  int64_t version() const;
  const Mesh& template_mesh() const;  // topology of every face
  const std::vector<std::string>& expressions() const;
  int neutral_expression() const;
  int64_t content_dim() const;
  int64_t style_dim() const;

  // Translations (Transfer, Neutralize, GenerateRig) of a face x with
  // content c and own style s_x to a style s return decode(c, s), or, for a
  // bundle trained with the residual option (architecture.residual, the
  // default preset's), x + decode(c, s) - decode(c, s_x): the input's detail
  // that the codes do not hold is kept exactly, the network supplies the
  // change of expression, and translating a face to its own style returns it
  // unchanged. Decode and Interpolate always decode.
  bool residual() const;

  absl::StatusOr<Codes> Encode(const std::vector<Positions>& faces) const;
  // content.size() == style.size() == batch.
  absl::StatusOr<std::vector<Positions>> Decode(const Codes& codes) const;
  // For each content face: decode(content(face), s) with
  // s = s_neutral + alpha * (s_target - s_neutral) (alpha = 1: the target).
  absl::StatusOr<std::vector<Positions>> Transfer(
      const std::vector<Positions>& content_faces, const StyleSource& style,
      float alpha = 1.0f) const;
  // decode(content(face), s_neutral): s_neutral is the neutral class's mean
  // code, or the style of `neutral_face` when given.
  absl::StatusOr<std::vector<Positions>> Neutralize(
      const std::vector<Positions>& faces,
      const Positions* neutral_face = nullptr) const;
  // One face per t: codes (1 - t) a + t b in the chosen space (the other
  // space keeps a's code); t outside [0, 1] extrapolates.
  absl::StatusOr<std::vector<Positions>> Interpolate(
      const Positions& a, const Positions& b, const std::vector<float>& t,
      InterpolationSpace space) const;

  // The expression class's mean style code ([style_dim]); NotFound for an
  // unknown name.
  absl::StatusOr<std::vector<float>> ClassStyle(
      const std::string& expression) const;

  // Transfer with an explicit neutral reference (ignored, and a neutral face
  // not even encoded, when alpha == 1), returning the codes used too.
  absl::StatusOr<FacesWithCodes> TransferWithCodes(
      const std::vector<Positions>& content_faces, const StyleSource& style,
      float alpha, const NeutralSource& neutral) const;
  // Relative transfer, for a source whose neutral face is known (the
  // inputs offset copying takes): the source's change of style,
  // style(source_face) - style(source_neutral), scaled by alpha and added to
  // each content face's own style s_x, then translated as Transfer does
  // (residual or decode). What the style encoder still carries of the
  // source's identity cancels in the difference. For a neutral content face
  // this puts the source's expression on it; on an expressive one it adds to
  // its expression. docs/results.md measures it against Transfer.
  //
  // support_mm > 0 (mm; 0 = off) keeps the source's support: each output
  // vertex v moves from its content face by w_v times the translation's
  // change, w_v = min(1, |source_face_v - source_neutral_v| / support_mm),
  // so that what the source expression leaves still (a closed eye does not
  // move the chin) stays still on every target. Same topology means the same
  // vertex is the same anatomical point; choose support_mm above the
  // source's registration noise; kDefaultSupportMm is the evaluated choice
  // (docs/results.md). InvalidArgument when negative or not finite. The same
  // as Transfer with StyleFromChange.
  absl::StatusOr<std::vector<Positions>> TransferRelative(
      const std::vector<Positions>& content_faces, const Positions& source_face,
      const Positions& source_neutral, float alpha = 1.0f,
      float support_mm = 0.0f) const;
  // decode(content(face), s_neutral) for each face, s_neutral from `neutral`.
  absl::StatusOr<std::vector<Positions>> Neutralize(
      const std::vector<Positions>& faces, const NeutralSource& neutral) const;
  // Interpolate with endpoints given as faces or codes.
  absl::StatusOr<std::vector<Positions>> Interpolate(
      const FaceSource& a, const FaceSource& b, const std::vector<float>& t,
      InterpolationSpace space) const;
  // A blendshape rig: for each expression class named in `expressions`
  // (empty: every class, in expressions() order), decode(content(face), s)
  // with s = s_neutral + alpha * (class_code - s_neutral). One face per
  // class, in the order of `expressions` (or expressions()). NotFound for an
  // unknown class.
  absl::StatusOr<std::vector<Positions>> GenerateRig(
      const Positions& face, const std::vector<std::string>& expressions,
      float alpha = 1.0f,
      const NeutralSource& neutral = NeutralFromClass{}) const;

 private:
  struct State;
  explicit FaceModel(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_FACE_MODEL_H_
