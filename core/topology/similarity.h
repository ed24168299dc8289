// Similarity transforms (uniform scale, rotation, translation) between two
// frames, and their least-squares fit to paired points (Umeyama 1991, through
// Eigen::umeyama). Registration finds a user mesh's frame with them: any
// unit (mm or metres), any pose.
#ifndef FACETUNE_CORE_TOPOLOGY_SIMILARITY_H_
#define FACETUNE_CORE_TOPOLOGY_SIMILARITY_H_

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// y = scale * rotation * x + translation.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
  Positions Apply(const Positions& x) const;
  Similarity Inverse() const;
  // (this o other)(x) = this(other(x)).
  Similarity Compose(const Similarity& other) const;
};

// The similarity minimizing sum_i w_i |S(from_i) - to_i|^2 over rows with
// w_i > 0 (all rows when `weights` is empty); [n, 3] each. InvalidArgument
// for fewer than 3 such rows, mismatched sizes, non-finite values or
// points that are all (nearly) collinear.
absl::StatusOr<Similarity> FitSimilarity(const Eigen::MatrixX3d& from,
                                         const Eigen::MatrixX3d& to,
                                         const Eigen::VectorXd& weights = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_SIMILARITY_H_
