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
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"
#include "core/model/model_requests.h"

namespace facetune {

namespace internal {
struct FaceModelState;
}  // namespace internal
class RetargetSession;

// The support rule of StyleFromChange: x + w_v (y_v - x_v) for each vertex
// v, w_v = min(1, |source_v - neutral_v| / T), i.e. the translation y of
// face x moving each vertex only as much as the source's change moved it.
// T = max(support_mm, SourceNoiseMm): on a noisy source (a scan) its still
// vertices move by the noise of two meshes, which would otherwise count as
// motion. All [V, 3] mm; support_mm > 0.
Positions KeepSourceSupport(const Positions& x, const Positions& y,
                            const Positions& source, const Positions& neutral,
                            float support_mm);

// The source's noise as the support rule sees it: kSupportNoiseFactor times
// the kSupportNoiseQuantile quantile of how far the source moved each vertex
// (`moved`, [V] mm). An expression leaves far more than that fraction of a
// face still, so on a clean source it is ~0 and T is support_mm; chosen on
// the noisy validation subjects (docs/results.md).
inline constexpr float kSupportNoiseQuantile = 0.02f;
inline constexpr float kSupportNoiseFactor = 8.0f;
float SourceNoiseMm(const Eigen::ArrayXf& moved);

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
  // Whether the bundle has a class support for GenerateRig (below).
  bool has_class_support() const;

  // "the template of model 'NAME' version N: V vertices, F triangles", as
  // errors about a face's topology name it.
  const std::string& topology_name() const;

  // An upper bound of the memory, bytes, that an operation on a batch of
  // `faces` faces (or shapes) allocates while it runs: the network's tensors
  // for min(faces, kMaxBatchFaces) faces at a time, plus the decoded inputs
  // and outputs of every face. Measured with the peak RSS of the server for
  // batches of 1 to 128 faces of the ICT template (server/README.md,
  // "Memory"): ~7.4 MiB per face for 64 channels, scaled with the widest
  // level's channels and the template's vertices. Callers budget with it.
  int64_t BatchWorkingBytes(int64_t faces) const;

  // The operations. Each checks its whole request first (InvalidArgument
  // naming the field, NotFound for an unknown expression), then runs under
  // torch::InferenceMode. A batch (meshes, codes, contents, t) holds 1 to
  // kMaxBatchFaces (core/util/limits.h) and runs as one tensor batch. A
  // result (face or code) that is not finite is InvalidArgument ("result i
  // is not finite"): finite inputs far beyond the model's range (coordinates
  // of 1e30 mm, huge codes) overflow float32 in the network.
  absl::StatusOr<std::vector<FaceCodes>> Encode(
      const EncodeRequest& request) const;
  absl::StatusOr<std::vector<Positions>> Decode(
      const DecodeRequest& request) const;
  absl::StatusOr<TransferResult> Transfer(const TransferRequest& request) const;
  absl::StatusOr<std::vector<Positions>> Neutralize(
      const NeutralizeRequest& request) const;
  absl::StatusOr<std::vector<Positions>> Interpolate(
      const InterpolateRequest& request) const;
  // One face per class, in the order of request.expressions (or
  // expressions()); at most kMaxRigShapes, decoded kMaxBatchFaces at a time.
  // With the bundle's class support (BundleContents::class_support) and
  // request.class_support, each shape keeps only its class's support: shape
  // = neutral + w_k * (shape - neutral), the neutral being the rig's own
  // neutral shape (decoded as well when not asked for), so a vertex the
  // class never moved in training stays exactly where the rig's neutral has
  // it, and the rig's morph targets are sparse.
  absl::StatusOr<std::vector<Positions>> GenerateRig(
      const GenerateRigRequest& request) const;
  // The expression class's mean style code ([style_dim]); NotFound for an
  // unknown name.
  absl::StatusOr<std::vector<float>> ClassStyle(
      const std::string& expression) const;

 private:
  // A stream's session computes the parts of Transfer that depend only on
  // the avatar once (core/model/retarget_session.h).
  friend class RetargetSession;
  explicit FaceModel(std::unique_ptr<const internal::FaceModelState> state);
  std::unique_ptr<const internal::FaceModelState> state_;
};

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_FACE_MODEL_H_
