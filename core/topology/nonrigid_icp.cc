#include "core/topology/nonrigid_icp.h"

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"

namespace facetune {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

// Undirected edges of a triangle mesh, each once, with how many triangles
// share it.
std::map<std::pair<int32_t, int32_t>, int> EdgeCounts(const Triangles& t) {
  std::map<std::pair<int32_t, int32_t>, int> edges;
  for (int64_t f = 0; f < t.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = t(f, k), b = t(f, (k + 1) % 3);
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  }
  return edges;
}

}  // namespace

NicpTarget::NicpTarget(const Mesh& target) : tree(target) {
  const Triangles& t = target.triangles;
  std::vector<bool> boundary_vertex(target.num_vertices(), false);
  for (const auto& [e, n] : EdgeCounts(t)) {
    if (n == 1) boundary_vertex[e.first] = boundary_vertex[e.second] = true;
  }
  face_normals.resize(t.rows());
  touches_boundary.resize(t.rows());
  for (int64_t f = 0; f < t.rows(); ++f) {
    const Eigen::Vector3d a = target.positions.row(t(f, 0)).cast<double>();
    const Eigen::Vector3d b = target.positions.row(t(f, 1)).cast<double>();
    const Eigen::Vector3d c = target.positions.row(t(f, 2)).cast<double>();
    face_normals[f] = (b - a).cross(c - a).normalized();
    touches_boundary[f] = boundary_vertex[t(f, 0)] ||
                          boundary_vertex[t(f, 1)] || boundary_vertex[t(f, 2)];
  }
}

Matches MatchToTarget(const Positions& positions, const Positions& normals,
                      const NicpTarget& target, const NicpOptions& o) {
  const int64_t n = positions.rows();
  Matches m;
  m.points.resize(n);
  m.weight = Eigen::VectorXd::Zero(n);
  const double max_d2 = o.max_distance * o.max_distance;
  const double min_cos = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  for (int64_t i = 0; i < n; ++i) {
    const SurfacePoint p =
        target.tree.Closest(positions.row(i).transpose().cast<double>());
    m.points[i] = p;
    const bool near = p.squared_distance <= max_d2;
    const bool inside = !target.touches_boundary[p.face];
    const double cos =
        normals.row(i).cast<double>().dot(target.face_normals[p.face]);
    if (near && inside && cos >= min_cos) m.weight[i] = 1;
  }
  return m;
}

absl::StatusOr<Positions> NonRigidIcp(const Mesh& source,
                                      const NicpTarget& target,
                                      const NicpOptions& o,
                                      const Eigen::VectorXd& vertex_weight) {
  const int64_t n = source.num_vertices();
  if (vertex_weight.size() != 0 &&
      (vertex_weight.size() != n || (vertex_weight.array() < 0).any())) {
    return absl::InvalidArgumentError("NonRigidIcp: bad vertex weights");
  }
  for (size_t k = 1; k < o.stiffness.size(); ++k) {
    if (!(o.stiffness[k] <= o.stiffness[k - 1])) {
      return absl::InvalidArgumentError(
          "NonRigidIcp: the stiffness schedule must decrease");
    }
  }
  const auto edge_counts = EdgeCounts(source.triangles);
  const int64_t m = static_cast<int64_t>(edge_counts.size());
  if (m == 0) return absl::InvalidArgumentError("NonRigidIcp: no edges");
  // Stiffness part (M (x) G)^T (M (x) G), once; the data part changes.
  std::vector<Eigen::Triplet<double>> st;
  st.reserve(8 * m);
  const double g[4] = {1, 1, 1, o.gamma};
  int64_t row = 0;
  for (const auto& [e, count] : edge_counts) {
    for (int k = 0; k < 4; ++k, ++row) {
      st.emplace_back(row, 4 * e.first + k, g[k]);
      st.emplace_back(row, 4 * e.second + k, -g[k]);
    }
  }
  SparseMatrix mg(4 * m, 4 * n);
  mg.setFromTriplets(st.begin(), st.end());
  const SparseMatrix stiff = SparseMatrix(mg.transpose()) * mg;
  Eigen::MatrixXd d(n, 4);  // homogeneous source vertices
  d.leftCols<3>() = source.positions.cast<double>();
  d.col(3).setOnes();
  Positions current = source.positions;
  Eigen::SimplicialLDLT<SparseMatrix> solver;
  bool analysed = false;
  for (const double alpha : o.stiffness) {
    for (int it = 0; it < o.iterations; ++it) {
      const Positions normals = VertexNormals(Mesh{current, source.triangles});
      const Matches match = MatchToTarget(current, normals, target, o);
      // D^T W^2 D is block diagonal: 4x4 per vertex; D^T W^2 U likewise.
      std::vector<Eigen::Triplet<double>> dt;
      dt.reserve(16 * n);
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4 * n, 3);
      for (int64_t i = 0; i < n; ++i) {
        double w = match.weight[i];
        if (vertex_weight.size() != 0) w *= vertex_weight[i];
        const double w2 = w * w;
        for (int a = 0; a < 4; ++a) {
          for (int b = 0; b < 4; ++b) {
            // The pattern stays the same for every solve.
            dt.emplace_back(4 * i + a, 4 * i + b, w2 * d(i, a) * d(i, b));
          }
          rhs.row(4 * i + a) = w2 * d(i, a) * match.points[i].point.transpose();
        }
      }
      SparseMatrix data(4 * n, 4 * n);
      data.setFromTriplets(dt.begin(), dt.end());
      const SparseMatrix lhs = alpha * alpha * stiff + data;
      if (!analysed) {
        solver.analyzePattern(lhs);
        analysed = true;
      }
      solver.factorize(lhs);
      if (solver.info() != Eigen::Success) {
        return absl::InternalError(
            absl::StrCat("NonRigidIcp: the solve failed at stiffness ", alpha));
      }
      const Eigen::MatrixXd x = solver.solve(rhs);  // [4n, 3]
      for (int64_t i = 0; i < n; ++i) {
        current.row(i) = (d.row(i) * x.middleRows(4 * i, 4)).cast<float>();
      }
    }
  }
  return current;
}

}  // namespace facetune
