#include "core/data/user_mesh.h"

#include <Eigen/LU>
#include <cmath>
#include <numeric>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

double Falloff(double d, const CarryOptions& o) {
  if (d <= o.full_within_mm) return 1.0;
  if (d >= o.zero_beyond_mm) return 0.0;
  const double u =
      (d - o.full_within_mm) / (o.zero_beyond_mm - o.full_within_mm);
  return 0.5 * (1.0 + std::cos(M_PI * u));
}

}  // namespace

double UserUnitsPerMm(const Similarity& to_user) {
  constexpr double kUnits[] = {1.0, 0.1, 1.0 / 25.4, 0.001};
  double best = to_user.scale, best_ratio = std::log(1.4);
  for (const double u : kUnits) {
    const double r = std::abs(std::log(to_user.scale / u));
    if (r < best_ratio) {
      best_ratio = r;
      best = u;
    }
  }
  return best;
}

absl::Status CheckCorrespondence(const Registration& r,
                                 int64_t template_faces) {
  const Similarity& s = r.to_user;
  if (!(s.scale > 0) || !std::isfinite(s.scale) || !s.rotation.allFinite() ||
      !s.translation.allFinite() ||
      !(s.rotation.transpose() * s.rotation)
           .isApprox(Eigen::Matrix3d::Identity(), 1e-4) ||
      !(s.rotation.determinant() > 0)) {
    return absl::InvalidArgumentError(
        "to_user: need a finite scale > 0 and a proper rotation");
  }
  for (size_t j = 0; j < r.user_to_template.size(); ++j) {
    const SurfacePoint& p = r.user_to_template[j];
    const bool weights_ok = std::isfinite(p.barycentric[0]) &&
                            std::isfinite(p.barycentric[1]) &&
                            std::isfinite(p.barycentric[2]) &&
                            std::abs(p.barycentric.sum() - 1.0) < 1e-3;
    if (p.face < 0 || p.face >= template_faces || !weights_ok ||
        !(p.squared_distance >= 0) || !std::isfinite(p.squared_distance)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "user vertex ", j, ": triangle ", p.face, " (the template has ",
          template_faces,
          "), barycentric weights that are finite and sum to 1 and a "
          "finite distance are needed"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<CarriedMesh> CarryToUserMesh(
    const Mesh& user, const Registration& r, const Triangles& tri,
    const Positions& before, const Positions& after, const CarryOptions& o) {
  const int64_t n = user.num_vertices();
  if (static_cast<int64_t>(r.user_to_template.size()) != n ||
      before.rows() != after.rows() || before.rows() != r.face.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "CarryToUserMesh: ", n, " user vertices, ", r.user_to_template.size(),
        " correspondences, template faces of ", before.rows(), " and ",
        after.rows(), " vertices (registered: ", r.face.rows(), ")"));
  }
  if (!(o.full_within_mm >= 0) || !(o.zero_beyond_mm > o.full_within_mm)) {
    return absl::InvalidArgumentError(
        "CarryToUserMesh: need 0 <= full_within_mm < zero_beyond_mm");
  }
  RETURN_IF_ERROR(CheckCorrespondence(r, tri.rows()));
  const Eigen::Matrix3d to_user = r.to_user.scale * r.to_user.rotation;
  std::vector<Eigen::Vector3d> moved(n);
  for (int64_t j = 0; j < n; ++j) {
    const SurfacePoint& p = r.user_to_template[j];
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const int32_t v = tri(p.face, k);
      d += p.barycentric[k] *
           (after.row(v) - before.row(v)).transpose().cast<double>();
    }
    moved[j] = Falloff(std::sqrt(p.squared_distance), o) * (to_user * d);
  }
  int count = 0;
  const std::vector<int> part = ConnectedComponents(user, &count);
  std::vector<int64_t> size(count, 0);
  for (const int c : part) ++size[c];
  const int largest = static_cast<int>(
      std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<Eigen::Vector3d> mean(count, Eigen::Vector3d::Zero());
  for (int64_t j = 0; j < n; ++j) mean[part[j]] += moved[j] / size[part[j]];
  CarriedMesh out;
  out.separate_parts = count - 1;
  out.positions = user.positions;
  for (int64_t j = 0; j < n; ++j) {
    Eigen::Vector3d d = moved[j];
    if (part[j] != largest) {
      ++out.separate_vertices;
      d = o.separate_parts == SeparateParts::kRigid ? mean[part[j]]
                                                    : Eigen::Vector3d::Zero();
    }
    out.positions.row(j) += d.transpose().cast<float>();
  }
  return out;
}

}  // namespace facetune
