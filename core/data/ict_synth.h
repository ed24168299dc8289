// The ict-coupled benchmark: faces with known identity and expression, built
// on the ICT-FaceKit linear model (../shared/data/ict-face), with an
// identity-dependent expression model so that copying offsets between faces
// is NOT exact (it is on the raw linear model). docs/dataset.md describes
// the model and its measured properties.
//
// Face = identity + expression:
//   identity  X_c = N + sum_i a_ci D_i,          a_ci ~ N(0, sigma^2)
//   expression, for FaceScape class s with ICT recipe {(k, w_k)}:
//     linear part  d_v = sum_k w'_k E_k(v)   (all blendshapes but jawOpen)
//                  w'_k = w_k * intensity_c * (1 +- asymmetry_c on _L / _R)
//     morphology   d'_v = s_cv R_cv d_v, where s_cv = (1 + g_s (r_cv - 1))^p
//                  (clamped) from the smoothed local edge-length ratio r_cv
//                  of X_c to N, and R_cv rotates N's smoothed vertex normal
//                  onto X_c's, its angle amplified by g_r and capped;
//     jaw          jawOpen is a hinge: X_c rotates about the x axis through
//                  an identity-specific pivot p_c by w' * theta_max * m_v
//                  (m_v: ICT's jawOpen displacement, normalised to [0, 1]).
//   x_{c,s} = hinge(X_c) + d'.
// Thread-safety: an IctSynth is immutable after Create(); its methods are
// const and reentrant.
#ifndef FACETUNE_CORE_DATA_ICT_SYNTH_H_
#define FACETUNE_CORE_DATA_ICT_SYNTH_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/data/scan_noise.h"
#include "core/mesh/mesh.h"

namespace facetune {

// The ICT-FaceKit model as shipped in ../shared/data/ict-face.
struct IctModel {
  Mesh neutral;                               // template N: 6,706 vertices, mm
  std::vector<Positions> identity_modes;      // 100 x [V, 3]: +1 sd offsets D_i
  std::vector<std::string> blendshape_names;  // 53 ARKit-style names
  std::vector<Positions> blendshapes;         // 53 x [V, 3] offsets E_k
  std::vector<int> landmarks;                 // 68 vertex indices, -1 if absent
};

// Reads neutral.obj, identity/identityNNN.obj, expression/*.obj and
// landmarks68.txt; checks every mesh against the template.
absl::StatusOr<IctModel> LoadIctModel(const std::string& dir, int threads = 2);

// One FaceScape expression as a weighted sum of ICT blendshapes.
struct ExpressionRecipe {
  std::string name;                                  // FaceScape class name
  std::vector<std::pair<std::string, float>> terms;  // (blendshape, weight)
};
// The 20 FaceScape expressions, in kFaceScapeExpressions order.
std::vector<ExpressionRecipe> FaceScapeRecipes();
// The ICT shape set: "neutral", then each of the model's blendshapes alone at
// weight 1, named as the blendshape (ICT's ARKit-style names, sorted: 54
// classes for ICT-FaceKit's 53 shapes). The classes of an ARKit-style rig.
std::vector<ExpressionRecipe> IctShapeRecipes(const IctModel& model);

// Which expressions a synthetic dataset holds: FaceScape's 20 ("facescape",
// the main benchmark) or every ICT blendshape on its own ("ict").
enum class ExpressionSet { kFaceScape, kIctShapes };
absl::StatusOr<ExpressionSet> ParseExpressionSet(const std::string& name);
std::string ExpressionSetName(ExpressionSet set);

// The identity-dependent coupling of expression and morphology
// (docs/dataset.md): the main benchmark's law (above), or the second law of
// the variant set, a different mechanism (core/data/ict_law_b.h):
//   warp      d' = M_cv d: the offsets turn and stretch with the smooth
//             shape of the face, not its local mesh: J_cv, the Jacobian at
//             N_v of the cubic polynomial map that best takes N onto X_c
//             (least squares over all vertices), polar-decomposed J = R U,
//             M = R^g_w U^gamma (angle and eigenvalues amplified, clamped);
//   jaw       a hinge whose pivot and axis follow the subject's own jaw
//             angles: the pivot moves with the mean identity offset of the
//             jaw-angle landmarks (amplified), the axis turns with the line
//             between them (angle amplified, capped);
//   tissue    incompressible soft tissue: where the expression shrinks the
//             skin's area by exp(lambda) the surface moves along the normal
//             by t_cv (exp(-lambda) - 1), t_cv growing with how far X_c lies
//             outside N there.
enum class CouplingLaw { kIctCoupled, kIctCoupledB };
// "ict-coupled", "ict-coupled-b".
absl::StatusOr<CouplingLaw> ParseCouplingLaw(const std::string& name);
std::string CouplingLawName(CouplingLaw law);

// The second law's constants, fixed with its offset-copy figure before any
// training on it (docs/dataset.md "Variants").
struct LawBOptions {
  int warp_degree = 3;            // of the polynomial shape warp
  double stretch_exponent = 5.0;  // gamma
  double min_stretch = 0.5;       // clamp of U^gamma's eigenvalues
  double max_stretch = 2.0;
  double warp_rotation_gain = 5.0;  // g_w
  double max_warp_rotation_deg = 25.0;
  double tissue_mm = 8.0;      // t on the template
  double tissue_gain = 6.0;    // mm of t per mm of outward offset
  double min_tissue_mm = 1.0;  // clamp of t
  double max_tissue_mm = 15.0;
  double max_bulge_mm = 4.0;     // clamp of the outward displacement
  double max_thinning_mm = 0.5;  // clamp of the inward displacement
  double hinge_gain = 6.0;       // pivot shift per mm of jaw-angle offset
  double axis_tilt_gain = 6.0;   // amplification of the axis's tilt
  double max_axis_tilt_deg = 20.0;
};

struct SynthOptions {
  int subjects = 330;
  uint64_t seed = 1;
  double identity_sigma = 1.0;  // sd of identity coefficients, in mode sds
  // Identity-dependent expression model.
  double scale_gain = 4.0;        // g_s: amplifies local size differences
  double scale_exponent = 1.5;    // p: nonlinear size law
  double rotation_gain = 2.0;     // g_r: amplifies normal rotation angles
  int smoothing_iterations = 10;  // neighbour averaging of ratio and normals
  double min_scale = 0.5;         // clamp of the size factor s
  double max_scale = 2.0;
  double max_rotation_deg = 25.0;  // cap of the amplified normal rotation
  double pivot_shift_mm = 8.0;  // sd of the identity-specific jaw pivot shift
  // Per-subject style: the part no transfer method can know (the floor).
  double intensity_sigma = 0.08;  // log-normal sd of expression intensity
  double asymmetry_sigma = 0.05;  // sd of left/right weight asymmetry
  ExpressionSet expressions = ExpressionSet::kFaceScape;
  CouplingLaw law = CouplingLaw::kIctCoupled;
  LawBOptions law_b;  // used by CouplingLaw::kIctCoupledB only
  // Scan-like noise on every written mesh (core/data/scan_noise.h): sd of the
  // independent part, the smooth field's sd being twice it. 0: clean, the
  // main benchmark.
  double noise_mm = 0.0;
  int threads = 2;
};

// Everything that defines one synthetic subject.
struct SubjectParams {
  std::vector<double> identity;  // [100] coefficients a_c
  double intensity = 1.0;        // multiplies every expression weight
  double asymmetry = 0.0;        // _L weights * (1 + a), _R * (1 - a)
  Eigen::Vector3d pivot_shift = Eigen::Vector3d::Zero();  // mm
};

namespace ict {
class LawB;
}  // namespace ict

class IctSynth {
 public:
  static absl::StatusOr<IctSynth> Create(IctModel model,
                                         const SynthOptions& options);

  const IctModel& model() const { return model_; }
  const SynthOptions& options() const { return options_; }
  const std::vector<ExpressionRecipe>& recipes() const { return recipes_; }

  // Deterministic in (options.seed, index).
  SubjectParams DrawSubject(int index) const;
  // The subject's neutral face X_c, [V, 3] float32 mm.
  Positions Identity(const SubjectParams& subject) const;
  // Expression `expression` (index into recipes()) on the face of `shape`
  // with the per-subject style (intensity, asymmetry) of `style`; pass the
  // same subject twice for the ground truth. [V, 3] float32 mm. Clean: the
  // scan noise (options.noise_mm) is added by GenerateIctCoupled.
  Positions Expression(const SubjectParams& shape, const SubjectParams& style,
                       int expression) const;
  // A blend of blendshapes with the same coupling (what a rig's weights
  // stand for): as Expression, for the recipe that weighs blendshape
  // model().blendshape_names[k] by weights[k] ([53], any real weights; 0:
  // unused). InvalidArgument for another size.
  absl::StatusOr<Positions> Blend(const SubjectParams& shape,
                                  const SubjectParams& style,
                                  const std::vector<float>& weights) const;

 private:
  IctSynth() = default;
  struct Term;
  // A recipe's face: the linear part d with the style's weights ([V, 3] mm),
  // coupled to the shape's morphology by the law, and the jaw hinge.
  Positions Apply(const SubjectParams& shape, const SubjectParams& style,
                  const std::vector<Term>& terms, float jaw_weight) const;
  // The main law: size, orientation, jaw hinge.
  Positions CoupledA(const Positions& x, const Eigen::MatrixXd& d, float jaw_w,
                     const SubjectParams& shape) const;
  IctModel model_;
  SynthOptions options_;
  std::vector<ExpressionRecipe> recipes_;
  // Per recipe: blendshape indices and weights, with jawOpen split out.
  struct Term {
    int blendshape;
    float weight;
    int side;  // -1 left (_L), +1 right (_R), 0 none
  };
  std::vector<std::vector<Term>> terms_;
  int jaw_blendshape_ = -1;                   // index of jawOpen
  std::vector<float> jaw_weight_;             // per recipe, jawOpen weight
  std::vector<std::vector<int>> neighbours_;  // 1-ring per vertex
  std::vector<float> jaw_mask_;               // [V] in [0, 1]
  Eigen::Vector3d pivot_;                     // template jaw pivot, mm
  double theta_max_ = 0;                      // radians at jawOpen weight 1
  std::vector<Eigen::Vector3d> pivot_basis_;  // [10] mm per identity coeff
  std::shared_ptr<const ict::LawB> law_b_;    // CouplingLaw::kIctCoupledB
};

// The scan noise of SynthOptions::noise_mm.
ScanNoiseOptions IctScanNoise(const SynthOptions& options);

// Generates options.subjects subjects in FaceScape layout under out_dir:
// <out>/subject_NNN/models_reg/<k>_<name>.obj, and <out>/metadata.json with
// the seed, options, recipes and every subject's parameters (enough to
// regenerate the ground truth). With options.noise_mm > 0 every mesh, the
// ground truth included, gets its own scan noise (seed ScanNoiseSeed(seed,
// subject, expression)), and metadata.json records the law and the noise
// when they are not the defaults (absent: ict-coupled, clean). Returns the
// dataset as generated (float32 positions as written, after OBJ rounding to
// 9 digits, i.e. exact).
absl::StatusOr<Dataset> GenerateIctCoupled(const IctSynth& synth,
                                           const std::string& out_dir);

// The options that generated a dataset, read back from the text of its
// metadata.json (as GenerateIctCoupled writes it): the seed, the subject
// count, the coupling options, the law and its constants, the expression
// set and the scan noise. With them IctSynth regenerates every subject and
// any blend of its blendshapes (threads: 2). InvalidArgument naming the key
// for a file that is not such metadata.
absl::StatusOr<SynthOptions> SynthOptionsFromMetadata(
    const std::string& json_text);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_ICT_SYNTH_H_
