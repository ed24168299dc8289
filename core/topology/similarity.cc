#include "core/topology/similarity.h"

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"

namespace facetune {

Positions Similarity::Apply(const Positions& x) const {
  const Eigen::Matrix3d m = scale * rotation;
  Positions y(x.rows(), 3);
  for (int64_t i = 0; i < x.rows(); ++i) {
    y.row(i) = (m * x.row(i).transpose().cast<double>() + translation)
                   .transpose()
                   .cast<float>();
  }
  return y;
}

Similarity Similarity::Inverse() const {
  Similarity s;
  s.scale = 1.0 / scale;
  s.rotation = rotation.transpose();
  s.translation = -(s.scale * (s.rotation * translation));
  return s;
}

Similarity Similarity::Compose(const Similarity& o) const {
  Similarity s;
  s.scale = scale * o.scale;
  s.rotation = rotation * o.rotation;
  s.translation = Apply(o.translation);
  return s;
}

absl::StatusOr<Similarity> FitSimilarity(const Eigen::MatrixX3d& from,
                                         const Eigen::MatrixX3d& to,
                                         const Eigen::VectorXd& weights) {
  if (from.rows() != to.rows() ||
      (weights.size() != 0 && weights.size() != from.rows())) {
    return absl::InvalidArgumentError(
        absl::StrCat("FitSimilarity: ", from.rows(), " and ", to.rows(),
                     " points, ", weights.size(), " weights"));
  }
  std::vector<int64_t> rows;
  for (int64_t i = 0; i < from.rows(); ++i) {
    if (weights.size() == 0 || weights[i] > 0) rows.push_back(i);
  }
  if (rows.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a similarity needs at least 3 point pairs, got ", rows.size()));
  }
  Eigen::Matrix3Xd a(3, rows.size()), b(3, rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    a.col(k) = from.row(rows[k]).transpose();
    b.col(k) = to.row(rows[k]).transpose();
  }
  if (!a.allFinite() || !b.allFinite()) {
    return absl::InvalidArgumentError("FitSimilarity: non-finite points");
  }
  // Collinear (or coincident) points leave a rotation free.
  const Eigen::Matrix3Xd centred = a.colwise() - a.rowwise().mean();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(centred * centred.transpose());
  const Eigen::Vector3d sv = svd.singularValues();
  if (!(sv[1] > 1e-12 * std::max(sv[0], 1e-300))) {
    return absl::InvalidArgumentError(
        "the points of a similarity fit are collinear");
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, /*with_scaling=*/true);
  Similarity s;
  const Eigen::Matrix3d sr = t.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sr.determinant());
  s.rotation = sr / s.scale;
  s.translation = t.topRightCorner<3, 1>();
  return s;
}

}  // namespace facetune
