#include "core/topology/closest_point.h"

#include <algorithm>
#include <cassert>
#include <limits>

namespace facetune {
namespace {

constexpr int kLeafSize = 4;

// Closest point of segment [a, b] to p as the weight t of b: (1-t) a + t b.
double SegmentParameter(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0) return 0;
  return std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
}

double BoxSquaredDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                          const Eigen::Vector3d& hi) {
  double d = 0;
  for (int k = 0; k < 3; ++k) {
    const double e = std::max({lo[k] - p[k], 0.0, p[k] - hi[k]});
    d += e * e;
  }
  return d;
}

}  // namespace

Eigen::Vector3d ClosestPointBarycentric(const Eigen::Vector3d& p,
                                        const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b,
                                        const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a;
  const Eigen::Vector3d ac = c - a;
  const Eigen::Vector3d ap = p - a;
  const double d1 = ab.dot(ap);
  const double d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};  // vertex region a
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp);
  const double d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};  // vertex region b
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {  // edge ab
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp);
  const double d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};  // vertex region c
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {  // edge ac
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {  // edge bc
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double sum = va + vb + vc;
  if (sum > 0 && va >= 0 && vb >= 0 && vc >= 0) {  // interior
    const double v = vb / sum;
    const double w = vc / sum;
    return {std::max(0.0, 1 - v - w), v, w};
  }
  // Degenerate triangle (collinear corners): the best of the three edges.
  const double t_ab = SegmentParameter(p, a, b);
  const double t_ac = SegmentParameter(p, a, c);
  const double t_bc = SegmentParameter(p, b, c);
  const Eigen::Vector3d cand[3] = {
      {1 - t_ab, t_ab, 0}, {1 - t_ac, 0, t_ac}, {0, 1 - t_bc, t_bc}};
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d q = cand[k][0] * a + cand[k][1] * b + cand[k][2] * c;
    const double d = (p - q).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return cand[best];
}

TriangleTree::TriangleTree(const Mesh& mesh) {
  assert(mesh.num_faces() > 0);
  vertices_.reserve(mesh.num_vertices());
  for (int64_t i = 0; i < mesh.num_vertices(); ++i) {
    vertices_.push_back(mesh.positions.row(i).transpose().cast<double>());
  }
  std::vector<Eigen::Vector3d> centroids;
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    triangles_.push_back(mesh.triangles.row(f).transpose());
    centroids.push_back((vertices_[triangles_.back()[0]] +
                         vertices_[triangles_.back()[1]] +
                         vertices_[triangles_.back()[2]]) /
                        3.0);
    order_.push_back(static_cast<int32_t>(f));
  }
  nodes_.reserve(2 * order_.size() / kLeafSize + 2);
  Build(0, static_cast<int32_t>(order_.size()), &centroids);
}

int32_t TriangleTree::Build(int32_t begin, int32_t end,
                            std::vector<Eigen::Vector3d>* centroids) {
  const int32_t id = static_cast<int32_t>(nodes_.size());
  nodes_.emplace_back();
  Eigen::Vector3d lo =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  Eigen::Vector3d clo = lo, chi = hi;
  for (int32_t k = begin; k < end; ++k) {
    for (int corner = 0; corner < 3; ++corner) {
      const Eigen::Vector3d& v = vertices_[triangles_[order_[k]][corner]];
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    clo = clo.cwiseMin((*centroids)[order_[k]]);
    chi = chi.cwiseMax((*centroids)[order_[k]]);
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  if (end - begin <= kLeafSize) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  const int32_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid,
                   order_.begin() + end, [&](int32_t x, int32_t y) {
                     const double cx = (*centroids)[x][axis];
                     const double cy = (*centroids)[y][axis];
                     return cx < cy || (cx == cy && x < y);
                   });
  const int32_t left = Build(begin, mid, centroids);
  const int32_t right = Build(mid, end, centroids);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

SurfacePoint TriangleTree::Closest(const Eigen::Vector3d& query) const {
  SurfacePoint best;
  best.squared_distance = std::numeric_limits<double>::infinity();
  std::vector<int32_t> stack = {0};
  while (!stack.empty()) {
    const Node& node = nodes_[stack.back()];
    stack.pop_back();
    if (BoxSquaredDistance(query, node.lo, node.hi) >= best.squared_distance &&
        best.face >= 0) {
      continue;
    }
    if (node.left < 0) {
      for (int32_t k = node.begin; k < node.end; ++k) {
        const auto& t = triangles_[order_[k]];
        const Eigen::Vector3d& a = vertices_[t[0]];
        const Eigen::Vector3d& b = vertices_[t[1]];
        const Eigen::Vector3d& c = vertices_[t[2]];
        const Eigen::Vector3d bc = ClosestPointBarycentric(query, a, b, c);
        const Eigen::Vector3d q = bc[0] * a + bc[1] * b + bc[2] * c;
        const double d = (query - q).squaredNorm();
        if (d < best.squared_distance) {
          best.face = order_[k];
          best.barycentric = bc;
          best.point = q;
          best.squared_distance = d;
        }
      }
      continue;
    }
    const Node& l = nodes_[node.left];
    const Node& r = nodes_[node.right];
    const double dl = BoxSquaredDistance(query, l.lo, l.hi);
    const double dr = BoxSquaredDistance(query, r.lo, r.hi);
    // Push the farther child first so the nearer one is searched first.
    if (dl <= dr) {
      stack.push_back(node.right);
      stack.push_back(node.left);
    } else {
      stack.push_back(node.left);
      stack.push_back(node.right);
    }
  }
  return best;
}

}  // namespace facetune
