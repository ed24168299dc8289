// RetargetSession: one performance retargeted onto one avatar, frame by
// frame (the state of one facetune.v1 Retarget stream).
//
// What depends only on the session is computed once, in Create(): the
// avatar's normalized positions, content code and own style code, the
// performer's neutral style code (when the performer's neutral face is
// given), and for weight frames the avatar's whole rig (FaceModel::
// GenerateRig). A frame then costs one style encoding and one translation
// (mesh frames) or one linear blend of the rig (weight frames).
//
// Mesh frames, smoothing off: the output is bit-identical to FaceModel::
// Transfer with contents = {avatar}, the session's alpha and
//   * style = StyleFromChange{frame, performer_neutral, support_mm} when the
//     performer's neutral is known (the accurate form, docs/results.md);
//   * style = StyleFromMesh{frame} otherwise (neutral: the model's class).
// Transfer encodes each role of a request in its own batch for this reason.
//
// Weight frames: neutral + sum_k c_k (shape_k - neutral) over the avatar's
// rig, c the class weights that the frame's named weights map to (a model
// class by name, or an ARKit name for a model of ICT-FaceKit's shapes:
// browInnerUp and cheekPuff drive both ICT halves; names the model has no
// shape for, such as tongueOut, are accepted and unused).
//
// Smoothing (optional): a 1€ filter (core/model/one_euro_filter.h) over the
// style code of mesh frames (the change's face code when the performer's
// neutral is known) or over the weights, at time index / fps.
//
// Not thread-safe: a stream runs its frames one at a time, in order. The
// session keeps its FaceModel alive (a stream keeps its model version
// across hot reloads).
#ifndef FACETUNE_CORE_MODEL_RETARGET_SESSION_H_
#define FACETUNE_CORE_MODEL_RETARGET_SESSION_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/mesh/mesh.h"
#include "core/model/face_model.h"
#include "core/model/one_euro_filter.h"

namespace facetune {

struct RetargetOptions {
  // The performer at rest, [V, 3] mm; unset: frames are targets
  // (StyleFromMesh) rather than changes from it.
  std::optional<Positions> performer_neutral;
  // StyleFromChange.support_mm (with performer_neutral); mm, >= 0.
  float support_mm = kDefaultSupportMm;
  // Expression intensity, as TransferRequest::alpha; finite.
  float alpha = 1.0f;
  // Temporal smoothing; unset: off (each frame independent).
  std::optional<OneEuroOptions> smoothing;
  // Frames per second of the frame indices (time = index / fps, for the
  // smoothing), > 0.
  double fps = 60.0;
  // Names of the values of each weight frame, in order; empty: the session
  // takes mesh frames only (the rig is not generated).
  std::vector<std::string> weight_names;
};

class RetargetSession {
 public:
  // InvalidArgument naming the field ("avatar", "performer_neutral",
  // "weight_names[i]", "alpha", "support_mm", "fps", "smoothing") for a bad
  // option; the model's errors otherwise.
  static absl::StatusOr<std::unique_ptr<RetargetSession>> Create(
      std::shared_ptr<const FaceModel> model, const Positions& avatar,
      RetargetOptions options);
  ~RetargetSession();
  RetargetSession(const RetargetSession&) = delete;
  RetargetSession& operator=(const RetargetSession&) = delete;

  // The avatar with the expression of `face` ([V, 3] mm). `index` must be
  // greater than the previous frame's. InvalidArgument ("face: ..." or
  // "index ...") for a bad frame; the session is unchanged by it.
  absl::StatusOr<Positions> MeshFrame(int64_t index, const Positions& face);
  // The avatar's rig at `weights` (one value per weight_names entry,
  // finite). InvalidArgument for a session without weight_names, a wrong
  // count or a non-finite value.
  absl::StatusOr<Positions> WeightFrame(int64_t index,
                                        absl::Span<const float> weights);
  // Forgets the smoothing history (the next frame is not smoothed).
  void ResetSmoothing();

  const FaceModel& model() const;
  // weight_names entries that drive no shape of the model (e.g. tongueOut).
  const std::vector<std::string>& unused_weight_names() const;
  // Memory the session holds, bytes (its rig, cached faces and codes).
  int64_t state_bytes() const;

 private:
  struct State;
  explicit RetargetSession(std::unique_ptr<State> state);
  absl::Status CheckIndex(int64_t index) const;
  std::unique_ptr<State> state_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_RETARGET_SESSION_H_
