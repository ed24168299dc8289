#include "core/data/user_head_benchmark.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/topology/decimate.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

using Weights = std::vector<std::pair<int32_t, float>>;

Weights Midpoint(const Weights& a, const Weights& b) {
  std::map<int32_t, float> sum;
  for (const auto& [v, w] : a) sum[v] += 0.5f * w;
  for (const auto& [v, w] : b) sum[v] += 0.5f * w;
  return Weights(sum.begin(), sum.end());
}

// A UV sphere (or the part of an ellipsoid with local z below z_max) as a
// separate component appended to `m`.
void AddEllipsoid(const Eigen::Vector3d& centre, const Eigen::Vector3d& radii,
                  double z_max, int rings, int segments, Mesh* m,
                  std::vector<Weights>* on_template) {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::array<int32_t, 3>> faces;
  std::vector<int32_t> index((rings + 1) * segments, -1);
  for (int i = 0; i <= rings; ++i) {
    const double t = M_PI * (0.02 + 0.96 * i / rings);
    for (int j = 0; j < segments; ++j) {
      const double p = 2 * M_PI * j / segments;
      const Eigen::Vector3d u(std::sin(t) * std::cos(p), std::cos(t),
                              std::sin(t) * std::sin(p));
      if (u.z() * radii.z() > z_max) continue;
      index[i * segments + j] = static_cast<int32_t>(points.size());
      points.push_back(centre + radii.cwiseProduct(u));
    }
  }
  const int32_t base = static_cast<int32_t>(m->num_vertices());
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int32_t a = index[i * segments + j];
      const int32_t b = index[i * segments + (j + 1) % segments];
      const int32_t c = index[(i + 1) * segments + j];
      const int32_t d = index[(i + 1) * segments + (j + 1) % segments];
      if (a >= 0 && b >= 0 && c >= 0) faces.push_back({a, c, b});
      if (b >= 0 && c >= 0 && d >= 0) faces.push_back({b, c, d});
    }
  }
  const int64_t v0 = m->num_vertices(), f0 = m->num_faces();
  m->positions.conservativeResize(v0 + static_cast<int64_t>(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) {
    m->positions.row(v0 + static_cast<int64_t>(i)) =
        points[i].transpose().cast<float>();
  }
  m->triangles.conservativeResize(f0 + static_cast<int64_t>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      m->triangles(f0 + static_cast<int64_t>(f), k) = base + faces[f][k];
    }
  }
  on_template->resize(on_template->size() + points.size());
}

// The face remeshed: vertices with their template weights.
absl::StatusOr<Mesh> Remesh(const Positions& face, const Triangles& triangles,
                            const UserHeadOptions& o,
                            std::vector<Weights>* weights) {
  Mesh m{face, triangles};
  weights->assign(face.rows(), {});
  for (int64_t v = 0; v < face.rows(); ++v) {
    (*weights)[v] = {{static_cast<int32_t>(v), 1.0f}};
  }
  for (int s = 0; s < o.subdivisions; ++s) {
    std::vector<std::array<int32_t, 2>> parents;
    m = SubdivideMidpoint(m, &parents);
    for (const auto& [a, b] : parents) {
      weights->push_back(Midpoint((*weights)[a], (*weights)[b]));
    }
  }
  if (o.target_vertices > 0) {
    ASSIGN_OR_RETURN(Decimated d, Decimate(m, o.target_vertices));
    std::vector<Weights> kept;
    kept.reserve(d.kept.size());
    for (const int32_t v : d.kept) kept.push_back((*weights)[v]);
    *weights = std::move(kept);
    m = std::move(d.mesh);
  }
  return m;
}

// Removes the vertices with y above `y_cut` and the triangles using them.
void Crop(double y_cut, Mesh* m, std::vector<Weights>* weights) {
  std::vector<int32_t> remap(m->num_vertices(), -1);
  int32_t n = 0;
  for (int64_t v = 0; v < m->num_vertices(); ++v) {
    if (m->positions(v, 1) <= y_cut) remap[v] = n++;
  }
  std::vector<std::array<int32_t, 3>> faces;
  for (int64_t f = 0; f < m->num_faces(); ++f) {
    const std::array<int32_t, 3> t = {remap[m->triangles(f, 0)],
                                      remap[m->triangles(f, 1)],
                                      remap[m->triangles(f, 2)]};
    if (t[0] >= 0 && t[1] >= 0 && t[2] >= 0) faces.push_back(t);
  }
  // Vertices left in no triangle go too.
  std::vector<bool> used(n, false);
  for (const auto& t : faces) used[t[0]] = used[t[1]] = used[t[2]] = true;
  std::vector<int32_t> final_index(n, -1);
  int32_t kept = 0;
  for (int32_t v = 0; v < n; ++v) {
    if (used[v]) final_index[v] = kept++;
  }
  Mesh out;
  out.positions.resize(kept, 3);
  std::vector<Weights> w(kept);
  for (int64_t v = 0; v < m->num_vertices(); ++v) {
    if (remap[v] >= 0 && final_index[remap[v]] >= 0) {
      out.positions.row(final_index[remap[v]]) = m->positions.row(v);
      w[final_index[remap[v]]] = std::move((*weights)[v]);
    }
  }
  out.triangles.resize(static_cast<int64_t>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      out.triangles(static_cast<int64_t>(f), k) = final_index[faces[f][k]];
    }
  }
  *m = std::move(out);
  *weights = std::move(w);
}

Eigen::Vector3d LandmarkMean(const Positions& face,
                             const std::vector<int>& landmarks, int first,
                             int last) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = first; i <= last && i < static_cast<int>(landmarks.size());
       ++i) {
    if (landmarks[i] < 0) continue;
    sum += face.row(landmarks[i]).transpose().cast<double>();
    ++n;
  }
  return n > 0 ? Eigen::Vector3d(sum / n) : Eigen::Vector3d::Zero();
}

}  // namespace

absl::StatusOr<UserHead> MakeUserHead(const Positions& face,
                                      const Triangles& triangles,
                                      const std::vector<int>& landmarks,
                                      const UserHeadOptions& o) {
  if (triangles.rows() == 0 || face.rows() == 0) {
    return absl::InvalidArgumentError("MakeUserHead: a face with triangles");
  }
  UserHead head;
  std::vector<Weights> weights;
  ASSIGN_OR_RETURN(Mesh m, Remesh(face, triangles, o, &weights));
  const double y_cut = face.col(1).maxCoeff() - o.crop_mm;
  if (o.crop_mm > 0) Crop(y_cut, &m, &weights);
  head.cropped.assign(face.rows(), false);
  for (int64_t v = 0; v < face.rows(); ++v) {
    head.cropped[v] = o.crop_mm > 0 && face(v, 1) > y_cut - 2.0;
  }
  head.face_vertices = m.num_vertices();
  if (o.back_of_head) {
    const Eigen::Vector3d lo = face.colwise().minCoeff().cast<double>();
    const Eigen::Vector3d hi = face.colwise().maxCoeff().cast<double>();
    const Eigen::Vector3d centre(0.5 * (lo.x() + hi.x()),
                                 0.5 * (lo.y() + hi.y()), lo.z() + 10.0);
    const Eigen::Vector3d radii(0.55 * (hi.x() - lo.x()),
                                0.55 * (hi.y() - lo.y()), 100.0);
    AddEllipsoid(centre, radii, -15.0, 24, 48, &m, &weights);
  }
  if (o.eyeballs) {
    // Multi-PIE: 36-41 the subject's right eye, 42-47 the left.
    for (const auto& [first, last] : {std::pair{36, 41}, std::pair{42, 47}}) {
      const Eigen::Vector3d c = LandmarkMean(face, landmarks, first, last) -
                                Eigen::Vector3d(0, 0, 12.0);
      AddEllipsoid(c, Eigen::Vector3d::Constant(12.0), 1e9, 12, 24, &m,
                   &weights);
    }
  }
  // Shuffle vertices and triangles, then move to the user's frame.
  std::mt19937_64 rng(o.seed);
  std::vector<int32_t> order(m.num_vertices());  // new j <- old order[j]
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int32_t> inverse(order.size());
  for (size_t j = 0; j < order.size(); ++j) inverse[order[j]] = j;
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Eigen::Vector3d axis =
      Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
  head.to_user.rotation =
      Eigen::AngleAxisd(0.6 * std::abs(unit(rng)), axis).toRotationMatrix();
  head.to_user.scale = o.scale;
  head.to_user.translation =
      o.scale * 300.0 * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
  head.mesh.positions.resize(m.num_vertices(), 3);
  head.on_template.resize(order.size());
  for (size_t j = 0; j < order.size(); ++j) {
    const Eigen::Vector3d p =
        m.positions.row(order[j]).transpose().cast<double>();
    head.mesh.positions.row(j) =
        head.to_user.Apply(p).transpose().cast<float>();
    head.on_template[j] = std::move(weights[order[j]]);
  }
  std::vector<int64_t> face_order(m.num_faces());
  std::iota(face_order.begin(), face_order.end(), 0);
  std::shuffle(face_order.begin(), face_order.end(), rng);
  head.mesh.triangles.resize(m.num_faces(), 3);
  for (int64_t f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      head.mesh.triangles(f, k) = inverse[m.triangles(face_order[f], k)];
    }
  }
  return head;
}

Positions OnUserHead(const UserHead& head, const Positions& template_face) {
  Positions out = head.mesh.positions;
  for (size_t j = 0; j < head.on_template.size(); ++j) {
    if (head.on_template[j].empty()) continue;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (const auto& [v, w] : head.on_template[j]) {
      p += w * template_face.row(v).transpose().cast<double>();
    }
    out.row(static_cast<int64_t>(j)) =
        head.to_user.Apply(p).transpose().cast<float>();
  }
  return out;
}

Positions SmoothDetail(const Mesh& face, double amplitude_mm, int bumps,
                       uint64_t seed) {
  const Positions normals = VertexNormals(face);
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int64_t> vertex(0, face.num_vertices() - 1);
  std::uniform_real_distribution<double> sd(10.0, 25.0), sign(-1.0, 1.0);
  Eigen::VectorXd h = Eigen::VectorXd::Zero(face.num_vertices());
  for (int b = 0; b < bumps; ++b) {
    const Eigen::RowVector3f c = face.positions.row(vertex(rng));
    const double s = sd(rng), a = sign(rng) > 0 ? 1.0 : -1.0;
    for (int64_t v = 0; v < face.num_vertices(); ++v) {
      const double d2 = (face.positions.row(v) - c).squaredNorm();
      h[v] += a * std::exp(-0.5 * d2 / (s * s));
    }
  }
  const double peak = h.cwiseAbs().maxCoeff();
  if (peak > 0) h *= amplitude_mm / peak;
  Positions out(face.num_vertices(), 3);
  for (int64_t v = 0; v < face.num_vertices(); ++v) {
    out.row(v) = static_cast<float>(h[v]) * normals.row(v);
  }
  return out;
}

}  // namespace facetune
