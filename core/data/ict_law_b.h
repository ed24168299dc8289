// The second coupling law of the ict-coupled benchmark, "ict-coupled-b"
// (CouplingLaw::kIctCoupledB in core/data/ict_synth.h, docs/dataset.md
// "Variants"): offsets that turn and stretch with a smooth warp of the face,
// a jaw hinge that follows the subject's jaw angles, and incompressible soft
// tissue. Internal to core/data.
// Thread-safety: immutable after construction; Apply is const and reentrant.
#ifndef FACETUNE_CORE_DATA_ICT_LAW_B_H_
#define FACETUNE_CORE_DATA_ICT_LAW_B_H_

#include <Eigen/Core>
#include <vector>

#include "core/data/ict_synth.h"
#include "core/mesh/mesh.h"

namespace facetune::ict {

class LawB {
 public:
  // The template's quantities: `pivot` and `theta_max` are the main law's
  // template jaw pivot and calibrated opening angle (radians at weight 1,
  // signed), `jaw_mask` its [V] jawOpen mask in [0, 1].
  LawB(const IctModel& model, std::vector<std::vector<int>> neighbours,
       const SynthOptions& options, const Eigen::Vector3d& pivot,
       double theta_max, std::vector<float> jaw_mask);

  // The expression on the identity x = X_c, given its linear part d ([V, 3]
  // mm, the style's weights) and jawOpen weight jaw_w.
  Positions Apply(const Positions& x, const Eigen::MatrixXd& d,
                  double jaw_w) const;

  // M_cv = R^g_w U^gamma per vertex: the map applied to d on face x.
  std::vector<Eigen::Matrix3d> WarpTensors(const Positions& x) const;

 private:
  // The jaw hinge applied to x, [V, 3] mm.
  Eigen::MatrixXd Jaw(const Positions& x, double jaw_w) const;
  // The normal displacement of incompressible tissue on face x between the
  // surfaces `before` and `after` the expression's skin motion, [V, 3] mm.
  Eigen::MatrixXd Bulge(const Positions& x, const Positions& before,
                        const Positions& after) const;

  Positions neutral_;
  Triangles triangles_;
  std::vector<std::vector<int>> neighbours_;
  std::vector<Eigen::Vector3d> normals_;  // template's, smoothed
  // The polynomial warp: coefficients = fit_ * positions ([K, V] times
  // [V, 3]); its Jacobian at N_v = coefficients^T * gradient_[v] ([K, 3]).
  Eigen::MatrixXd fit_;
  std::vector<Eigen::MatrixXd> gradient_;
  LawBOptions options_;
  int smoothing_ = 10;
  Eigen::Vector3d pivot_;
  double theta_max_ = 0;
  std::vector<float> jaw_mask_;
  std::vector<int> jaw_angles_;  // landmark vertices of the hinge region
  int axis_left_ = 0, axis_right_ = 0;
};

}  // namespace facetune::ict

#endif  // FACETUNE_CORE_DATA_ICT_LAW_B_H_
