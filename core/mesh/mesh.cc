#include "core/mesh/mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <unordered_map>
#include <vector>

namespace facetune {

void CanonicalizeFaces(Triangles* t) {
  const int64_t n = t->rows();
  std::vector<std::array<int32_t, 3>> faces(static_cast<size_t>(n));
  for (int64_t f = 0; f < n; ++f) {
    int32_t a = (*t)(f, 0), b = (*t)(f, 1), c = (*t)(f, 2);
    if (b < a && b <= c) {
      faces[f] = {b, c, a};
    } else if (c < a && c < b) {
      faces[f] = {c, a, b};
    } else {
      faces[f] = {a, b, c};
    }
  }
  std::sort(faces.begin(), faces.end());
  for (int64_t f = 0; f < n; ++f) {
    t->row(f) << faces[f][0], faces[f][1], faces[f][2];
  }
}

bool SameTriangles(const Triangles& a, const Triangles& b) {
  if (a.rows() != b.rows()) return false;
  Triangles x = a, y = b;
  CanonicalizeFaces(&x);
  CanonicalizeFaces(&y);
  return x == y;
}

std::vector<int> ConnectedComponents(const Mesh& m, int* count) {
  std::vector<int> parent(m.num_vertices());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    const int a = find(m.triangles(f, 0));
    for (int k = 1; k < 3; ++k) parent[find(m.triangles(f, k))] = a;
  }
  std::vector<int> id(m.num_vertices(), -1), label(m.num_vertices(), -1);
  *count = 0;
  for (int64_t v = 0; v < m.num_vertices(); ++v) {
    const int r = find(v);
    if (id[r] < 0) id[r] = (*count)++;
    label[v] = id[r];
  }
  return label;
}

std::vector<int> LargestComponent(const Mesh& m) {
  int count = 0;
  const std::vector<int> label = ConnectedComponents(m, &count);
  std::vector<int64_t> size(count, 0);
  for (const int c : label) ++size[c];
  const int largest = static_cast<int>(
      std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<int> out;
  for (size_t v = 0; v < label.size(); ++v) {
    if (label[v] == largest) out.push_back(static_cast<int>(v));
  }
  return out;
}

bool MeshesEqual(const Mesh& a, const Mesh& b) {
  if (a.positions.rows() != b.positions.rows() ||
      a.triangles.rows() != b.triangles.rows()) {
    return false;
  }
  return std::memcmp(a.positions.data(), b.positions.data(),
                     sizeof(float) * a.positions.size()) == 0 &&
         std::memcmp(a.triangles.data(), b.triangles.data(),
                     sizeof(int32_t) * a.triangles.size()) == 0;
}

double MaxVertexDistance(const Positions& a, const Positions& b) {
  double max_sq = 0.0;
  const int64_t n = std::min(a.rows(), b.rows());
  for (int64_t i = 0; i < n; ++i) {
    max_sq = std::max(max_sq,
                      static_cast<double>((a.row(i) - b.row(i)).squaredNorm()));
  }
  return std::sqrt(max_sq);
}

Positions VertexNormals(const Mesh& mesh) {
  Positions normals = Positions::Zero(mesh.num_vertices(), 3);
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    bool valid = true;
    for (int k = 0; k < 3; ++k) {
      const int32_t v = mesh.triangles(f, k);
      valid &= v >= 0 && v < mesh.num_vertices();
    }
    if (!valid) continue;
    const Eigen::RowVector3f a = mesh.positions.row(mesh.triangles(f, 0));
    const Eigen::RowVector3f b = mesh.positions.row(mesh.triangles(f, 1));
    const Eigen::RowVector3f c = mesh.positions.row(mesh.triangles(f, 2));
    const Eigen::RowVector3f n = (b - a).cross(c - a);  // |n| = 2 * area
    if (!n.allFinite()) continue;
    for (int k = 0; k < 3; ++k) normals.row(mesh.triangles(f, k)) += n;
  }
  for (int64_t v = 0; v < normals.rows(); ++v) {
    const float len = normals.row(v).norm();
    if (len > 0) {
      normals.row(v) /= len;
    } else {
      normals.row(v).setZero();
    }
  }
  return normals;
}

double BoundingBoxDiagonal(const Positions& positions) {
  if (positions.rows() == 0) return 0.0;
  const Eigen::RowVector3f lo = positions.colwise().minCoeff();
  const Eigen::RowVector3f hi = positions.colwise().maxCoeff();
  return static_cast<double>((hi - lo).norm());
}

Mesh SubdivideMidpoint(const Mesh& mesh,
                       std::vector<std::array<int32_t, 2>>* parents) {
  if (parents != nullptr) parents->clear();
  const int64_t num_v = mesh.num_vertices();
  const int64_t num_f = mesh.num_faces();
  std::unordered_map<uint64_t, int32_t> edge_vertex;
  edge_vertex.reserve(static_cast<size_t>(num_f) * 2);
  std::vector<Eigen::RowVector3f> new_points;
  auto midpoint = [&](int32_t a, int32_t b) -> int32_t {
    const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) |
                         static_cast<uint32_t>(std::max(a, b));
    auto [it, inserted] = edge_vertex.try_emplace(
        key, static_cast<int32_t>(num_v + new_points.size()));
    if (inserted) {
      new_points.push_back(0.5f *
                           (mesh.positions.row(a) + mesh.positions.row(b)));
      if (parents != nullptr) parents->push_back({a, b});
    }
    return it->second;
  };
  Mesh out;
  out.triangles.resize(num_f * 4, 3);
  for (int64_t f = 0; f < num_f; ++f) {
    const int32_t a = mesh.triangles(f, 0), b = mesh.triangles(f, 1),
                  c = mesh.triangles(f, 2);
    const int32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
    out.triangles.row(4 * f + 0) << a, ab, ca;
    out.triangles.row(4 * f + 1) << ab, b, bc;
    out.triangles.row(4 * f + 2) << ca, bc, c;
    out.triangles.row(4 * f + 3) << ab, bc, ca;
  }
  out.positions.resize(num_v + static_cast<int64_t>(new_points.size()), 3);
  out.positions.topRows(num_v) = mesh.positions;
  for (size_t i = 0; i < new_points.size(); ++i) {
    out.positions.row(num_v + static_cast<int64_t>(i)) = new_points[i];
  }
  return out;
}

}  // namespace facetune
