#include "core/topology/normal_detail_basis.h"

#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"

namespace facetune {

absl::StatusOr<Eigen::MatrixXd> NormalDetailBasis(const Mesh& mesh,
                                                  int functions, double sd) {
  const int64_t v = mesh.num_vertices();
  if (mesh.triangles.rows() == 0 || functions < 1 || functions > v ||
      !(sd > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a normal detail basis needs a triangle mesh, 1 to ", v,
        " functions and sd > 0 (got ", functions, " functions, sd ", sd, ")"));
  }
  const Eigen::MatrixX3d x = mesh.positions.cast<double>();
  const Eigen::MatrixX3d normals = VertexNormals(mesh).cast<double>();
  // Farthest-point centres: each the vertex farthest from those chosen.
  std::vector<int64_t> centres = {0};
  Eigen::VectorXd nearest = (x.rowwise() - x.row(0)).rowwise().squaredNorm();
  while (static_cast<int>(centres.size()) < functions) {
    Eigen::Index far = 0;
    nearest.maxCoeff(&far);
    centres.push_back(far);
    nearest =
        nearest.cwiseMin((x.rowwise() - x.row(far)).rowwise().squaredNorm());
  }
  Eigen::MatrixXd basis(3 * v, functions);
  const double scale = -0.5 / (sd * sd);
  for (int j = 0; j < functions; ++j) {
    const Eigen::VectorXd d2 =
        (x.rowwise() - x.row(centres[j])).rowwise().squaredNorm();
    for (int64_t i = 0; i < v; ++i) {
      basis.block<3, 1>(3 * i, j) =
          std::exp(scale * d2[i]) * normals.row(i).transpose();
    }
  }
  return basis;
}

}  // namespace facetune
