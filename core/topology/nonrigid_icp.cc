#include "core/topology/nonrigid_icp.h"

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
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

// Edge k of triangle f (corner k to k + 1) to the triangle's third corner,
// perpendicular to the edge: the way into the surface from that edge.
Eigen::Vector3d InwardOf(const Positions& p, const Triangles& t, int64_t f,
                         int k) {
  const Eigen::Vector3d a = p.row(t(f, k)).cast<double>();
  const Eigen::Vector3d b = p.row(t(f, (k + 1) % 3)).cast<double>();
  const Eigen::Vector3d c = p.row(t(f, (k + 2) % 3)).cast<double>();
  const Eigen::Vector3d e = (b - a).normalized();
  const Eigen::Vector3d w = c - a;
  return w - w.dot(e) * e;
}

}  // namespace

NicpTarget::NicpTarget(const Mesh& target)
    : tree(target), positions(target.positions), triangles(target.triangles) {
  const Triangles& t = target.triangles;
  const std::map<std::pair<int32_t, int32_t>, int> edges = EdgeCounts(t);
  boundary_vertex.assign(target.num_vertices(), false);
  for (const auto& [e, n] : edges) {
    if (n == 1) boundary_vertex[e.first] = boundary_vertex[e.second] = true;
  }
  // Rims are the largest part's: a separate part's edge (a shell behind the
  // head, teeth) is no rim of the face.
  std::vector<bool> largest(target.num_vertices(), false);
  for (const int v : LargestComponent(target)) largest[v] = true;
  face_normals.resize(t.rows());
  boundary_edges.resize(t.rows());
  for (int64_t f = 0; f < t.rows(); ++f) {
    const Eigen::Vector3d a = target.positions.row(t(f, 0)).cast<double>();
    const Eigen::Vector3d b = target.positions.row(t(f, 1)).cast<double>();
    const Eigen::Vector3d c = target.positions.row(t(f, 2)).cast<double>();
    face_normals[f] = (b - a).cross(c - a).normalized();
    for (int k = 0; k < 3; ++k) {
      const int32_t u = t(f, k), v = t(f, (k + 1) % 3);
      boundary_edges[f][k] = edges.at({std::min(u, v), std::max(u, v)}) == 1;
      if (boundary_edges[f][k] && largest[t(f, k)]) {
        boundary_edge_list.emplace_back(f, k);
        boundary_inward.push_back(
            InwardOf(target.positions, t, f, k).normalized());
      }
    }
  }
}

bool NicpTarget::OnBoundary(const SurfacePoint& p) const {
  const Eigen::Vector3d& w = p.barycentric;
  for (int k = 0; k < 3; ++k) {
    // Edge k runs from corner k to k + 1: the point is on it when the
    // opposite corner's weight is 0; at corner k when the others' are.
    if (w[(k + 2) % 3] == 0 && boundary_edges[p.face][k]) return true;
    if (w[(k + 1) % 3] == 0 && w[(k + 2) % 3] == 0 &&
        boundary_vertex[triangles(p.face, k)]) {
      return true;
    }
  }
  return false;
}

SurfacePoint NicpTarget::ClosestOnBoundary(
    const Eigen::Vector3d& q, const Eigen::Vector3d& inward) const {
  SurfacePoint best;
  best.squared_distance = INFINITY;
  for (size_t e = 0; e < boundary_edge_list.size(); ++e) {
    if (boundary_inward[e].dot(inward) <= 0) continue;
    const auto& [f, k] = boundary_edge_list[e];
    const Eigen::Vector3d a = positions.row(triangles(f, k)).cast<double>();
    const Eigen::Vector3d b =
        positions.row(triangles(f, (k + 1) % 3)).cast<double>();
    const Eigen::Vector3d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t =
        len2 > 0 ? std::clamp((q - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d p = a + t * ab;
    const double d2 = (q - p).squaredNorm();
    if (d2 < best.squared_distance) {
      best.face = f;
      best.point = p;
      best.squared_distance = d2;
      best.barycentric.setZero();
      best.barycentric[k] = 1 - t;
      best.barycentric[(k + 1) % 3] = t;
    }
  }
  return best;
}

Positions RimInward(const Mesh& mesh) {
  const Triangles& t = mesh.triangles;
  // Each directed edge as (undirected key, triangle, k), sorted: an edge
  // alone under its key is a boundary edge. (A sort: this runs on every
  // closest-point round, where a map of edges would cost more.)
  std::vector<std::tuple<uint64_t, int64_t, int>> e;
  e.reserve(3 * t.rows());
  for (int64_t f = 0; f < t.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = t(f, k), v = t(f, (k + 1) % 3);
      e.emplace_back(uint64_t{std::min(u, v)} << 32 | std::max(u, v), f, k);
    }
  }
  std::sort(e.begin(), e.end());
  Eigen::MatrixX3d sum = Eigen::MatrixX3d::Zero(mesh.num_vertices(), 3);
  for (size_t i = 0; i < e.size(); ++i) {
    const uint64_t key = std::get<0>(e[i]);
    if ((i > 0 && std::get<0>(e[i - 1]) == key) ||
        (i + 1 < e.size() && std::get<0>(e[i + 1]) == key)) {
      continue;
    }
    const auto [_, f, k] = e[i];
    const Eigen::Vector3d in = InwardOf(mesh.positions, t, f, k).normalized();
    sum.row(t(f, k)) += in.transpose();
    sum.row(t(f, (k + 1) % 3)) += in.transpose();
  }
  Positions out = Positions::Zero(mesh.num_vertices(), 3);
  for (int64_t i = 0; i < sum.rows(); ++i) {
    if (sum.row(i).norm() > 1e-12) {
      out.row(i) = sum.row(i).normalized().cast<float>();
    }
  }
  return out;
}

Matches MatchToTarget(const Positions& positions, const Positions& normals,
                      const NicpTarget& target, const NicpOptions& o,
                      const Positions& rim_inward) {
  const int64_t n = positions.rows();
  Matches m;
  m.points.resize(n);
  m.weight = Eigen::VectorXd::Zero(n);
  m.rim.assign(static_cast<size_t>(n), false);
  const double max_d2 = o.max_distance * o.max_distance;
  const double min_cos = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  const double max_rim2 =
      o.max_boundary_match_distance * o.max_boundary_match_distance;
  const bool rims = o.max_boundary_match_distance > 0 && rim_inward.rows() == n;
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector3d q = positions.row(i).transpose().cast<double>();
    if (rims && !rim_inward.row(i).isZero()) {
      const SurfacePoint rim = target.ClosestOnBoundary(
          q, rim_inward.row(i).transpose().cast<double>());
      if (rim.squared_distance <= max_rim2 &&
          normals.row(i).cast<double>().dot(target.face_normals[rim.face]) >=
              min_cos) {
        m.points[i] = rim;
        m.weight[i] = 1;
        m.rim[i] = true;
        continue;
      }
    }
    const SurfacePoint p = target.tree.Closest(q);
    m.points[i] = p;
    const bool near = p.squared_distance <= max_d2;
    const bool inside = !target.OnBoundary(p);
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
  if (o.stiffness.empty() || !(o.stiffness.back() > 0) || o.iterations < 1) {
    return absl::InvalidArgumentError(
        "NonRigidIcp: the stiffness schedule needs positive values and at "
        "least one iteration");
  }
  for (size_t k = 1; k < o.stiffness.size(); ++k) {
    if (!(o.stiffness[k] <= o.stiffness[k - 1])) {
      return absl::InvalidArgumentError(
          "NonRigidIcp: the stiffness schedule must decrease");
    }
  }
  const auto edge_counts = EdgeCounts(source.triangles);
  if (edge_counts.empty()) {
    return absl::InvalidArgumentError("NonRigidIcp: no edges");
  }

  // The membrane M^T M (the graph Laplacian), once; the data part changes.
  std::vector<Eigen::Triplet<double>> lt;
  lt.reserve(4 * edge_counts.size());
  for (const auto& [e, count] : edge_counts) {
    lt.emplace_back(e.first, e.first, 1);
    lt.emplace_back(e.second, e.second, 1);
    lt.emplace_back(e.first, e.second, -1);
    lt.emplace_back(e.second, e.first, -1);
  }
  SparseMatrix membrane(n, n);
  membrane.setFromTriplets(lt.begin(), lt.end());
  const Eigen::MatrixXd rest = source.positions.cast<double>();
  SparseMatrix identity(n, n);
  identity.setIdentity();
  Positions current = source.positions;
  Eigen::SimplicialLDLT<SparseMatrix> solver;
  bool analysed = false;
  for (const double alpha : o.stiffness) {
    for (int it = 0; it < o.iterations; ++it) {
      const Positions normals = VertexNormals(Mesh{current, source.triangles});
      const Matches match =
          MatchToTarget(current, normals, target, o,
                        RimInward(Mesh{current, source.triangles}));
      Eigen::VectorXd w2(n);
      Eigen::MatrixXd rhs(n, 3);
      for (int64_t i = 0; i < n; ++i) {
        double w = match.weight[i];
        if (vertex_weight.size() != 0) w *= vertex_weight[i];
        w2[i] = w * w;
        rhs.row(i) = w2[i] * (match.points[i].point.transpose() - rest.row(i));
      }
      // W^2 on the diagonal: the identity's pattern, so that every solve
      // shares the one analysed.
      SparseMatrix lhs = alpha * alpha * membrane + identity;
      lhs.diagonal() += w2 - Eigen::VectorXd::Ones(n);
      if (!analysed) {
        solver.analyzePattern(lhs);
        analysed = true;
      }
      solver.factorize(lhs);
      if (solver.info() != Eigen::Success) {
        return absl::InternalError(
            absl::StrCat("NonRigidIcp: the solve failed at stiffness ", alpha));
      }
      const Eigen::MatrixXd u = solver.solve(rhs);  // [n, 3]
      if (solver.info() != Eigen::Success || !u.allFinite()) {
        return absl::InternalError(absl::StrCat(
            "NonRigidIcp: no finite displacement at stiffness ", alpha));
      }
      current = (rest + u).cast<float>();
    }
  }
  return current;
}

}  // namespace facetune
