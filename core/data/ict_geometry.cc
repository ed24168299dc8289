#include "core/data/ict_geometry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>

namespace facetune::ict {

std::vector<std::vector<int>> VertexNeighbours(const Mesh& m) {
  std::vector<std::set<int>> ring(static_cast<size_t>(m.num_vertices()));
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      ring[m.triangles(f, k)].insert(m.triangles(f, (k + 1) % 3));
      ring[m.triangles(f, k)].insert(m.triangles(f, (k + 2) % 3));
    }
  }
  std::vector<std::vector<int>> out;
  out.reserve(ring.size());
  for (const auto& r : ring) out.emplace_back(r.begin(), r.end());
  return out;
}

std::vector<Eigen::Vector3d> VertexNormals(const Positions& p,
                                           const Triangles& t) {
  std::vector<Eigen::Vector3d> n(static_cast<size_t>(p.rows()),
                                 Eigen::Vector3d::Zero());
  for (int64_t f = 0; f < t.rows(); ++f) {
    const Eigen::Vector3d a = p.row(t(f, 0)).cast<double>();
    const Eigen::Vector3d b = p.row(t(f, 1)).cast<double>();
    const Eigen::Vector3d c = p.row(t(f, 2)).cast<double>();
    const Eigen::Vector3d fn = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n[t(f, k)] += fn;
  }
  for (auto& v : n) {
    const double len = v.norm();
    v = len > 0 ? Eigen::Vector3d(v / len) : Eigen::Vector3d(0, 0, 1);
  }
  return n;
}

void SmoothNormals(const std::vector<std::vector<int>>& nb, int iterations,
                   std::vector<Eigen::Vector3d>* n) {
  std::vector<Eigen::Vector3d> tmp(n->size());
  for (int it = 0; it < iterations; ++it) {
    for (size_t v = 0; v < n->size(); ++v) {
      Eigen::Vector3d sum = (*n)[v];
      for (int u : nb[v]) sum += (*n)[u];
      tmp[v] = sum.normalized();
    }
    n->swap(tmp);
  }
}

void SmoothScalars(const std::vector<std::vector<int>>& nb, int iterations,
                   std::vector<double>* f) {
  std::vector<double> tmp(f->size());
  for (int it = 0; it < iterations; ++it) {
    for (size_t v = 0; v < f->size(); ++v) {
      double sum = (*f)[v];
      for (int u : nb[v]) sum += (*f)[u];
      tmp[v] = sum / static_cast<double>(nb[v].size() + 1);
    }
    f->swap(tmp);
  }
}

Eigen::Matrix3d RotateOnto(const Eigen::Vector3d& from,
                           const Eigen::Vector3d& to, double gain,
                           double max_angle) {
  const Eigen::Vector3d axis = from.cross(to);
  const double s = axis.norm();
  if (s < 1e-12) return Eigen::Matrix3d::Identity();
  const double angle = std::min(max_angle, gain * std::atan2(s, from.dot(to)));
  return Eigen::AngleAxisd(angle, axis / s).toRotationMatrix();
}

std::vector<double> VertexAreas(const Positions& p, const Triangles& t) {
  std::vector<double> a(static_cast<size_t>(p.rows()), 0.0);
  for (int64_t f = 0; f < t.rows(); ++f) {
    const Eigen::Vector3d x0 = p.row(t(f, 0)).cast<double>();
    const Eigen::Vector3d x1 = p.row(t(f, 1)).cast<double>();
    const Eigen::Vector3d x2 = p.row(t(f, 2)).cast<double>();
    const double third = (x1 - x0).cross(x2 - x0).norm() / 6.0;
    for (int k = 0; k < 3; ++k) a[t(f, k)] += third;
  }
  return a;
}

}  // namespace facetune::ict
