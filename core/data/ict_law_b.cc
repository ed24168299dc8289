#include "core/data/ict_law_b.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

#include "core/data/ict_geometry.h"

namespace facetune::ict {
namespace {

// Jaw-angle landmarks (68-point scheme) whose identity offset moves the hinge,
// and the pair whose direction tilts its axis.
constexpr int kJawAngleLandmarks[] = {3, 4, 5, 11, 12, 13};
constexpr int kAxisLeftLandmark = 4;
constexpr int kAxisRightLandmark = 12;

Eigen::Vector3d Row(const Positions& p, int v) {
  return p.row(v).cast<double>().transpose();
}

// f applied to a symmetric matrix's eigenvalues.
template <typename F>
Eigen::Matrix3d SymmetricFunction(const Eigen::Matrix3d& m, F f) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(m);
  Eigen::Vector3d l = es.eigenvalues();
  for (int i = 0; i < 3; ++i) l[i] = f(l[i]);
  return es.eigenvectors() * l.asDiagonal() * es.eigenvectors().transpose();
}

// The least-squares fit of a polynomial map of degree `degree` to
// positions given at the template's vertices: monomials of the template's
// centred, scaled coordinates; *fit ([K, V]) takes positions to the map's
// coefficients, (*gradient)[v] ([K, 3]) holds the monomials' gradients at N_v.
void WarpBasis(const Positions& neutral, int degree, Eigen::MatrixXd* fit,
               std::vector<Eigen::MatrixXd>* gradient) {
  const Eigen::MatrixXd p = neutral.cast<double>();
  const Eigen::RowVector3d centre = p.colwise().mean();
  const Eigen::MatrixXd centred = p.rowwise() - centre;
  const double scale = std::sqrt(centred.rowwise().squaredNorm().mean());
  const Eigen::MatrixXd q = centred / scale;
  std::vector<Eigen::Vector3i> powers;
  for (int total = 0; total <= std::max(1, degree); ++total) {
    for (int i = total; i >= 0; --i) {
      for (int j = total - i; j >= 0; --j) {
        powers.emplace_back(i, j, total - i - j);
      }
    }
  }
  const int64_t num_v = q.rows();
  const int num_k = static_cast<int>(powers.size());
  const auto pw = [](double b, int e) { return e <= 0 ? 1.0 : std::pow(b, e); };
  Eigen::MatrixXd basis(num_v, num_k);
  gradient->assign(static_cast<size_t>(num_v), Eigen::MatrixXd(num_k, 3));
  for (int64_t v = 0; v < num_v; ++v) {
    Eigen::MatrixXd& g = (*gradient)[v];
    for (int k = 0; k < num_k; ++k) {
      const Eigen::Vector3i& e = powers[k];
      const double x = q(v, 0), y = q(v, 1), z = q(v, 2);
      const double px = pw(x, e[0]), py = pw(y, e[1]), pz = pw(z, e[2]);
      basis(v, k) = px * py * pz;
      g(k, 0) = e[0] * pw(x, e[0] - 1) * py * pz / scale;
      g(k, 1) = e[1] * px * pw(y, e[1] - 1) * pz / scale;
      g(k, 2) = e[2] * px * py * pw(z, e[2] - 1) / scale;
    }
  }
  *fit = (basis.transpose() * basis).ldlt().solve(basis.transpose());
}

}  // namespace

LawB::LawB(const IctModel& model, std::vector<std::vector<int>> neighbours,
           const SynthOptions& options, const Eigen::Vector3d& pivot,
           double theta_max, std::vector<float> jaw_mask)
    : neutral_(model.neutral.positions),
      triangles_(model.neutral.triangles),
      neighbours_(std::move(neighbours)),
      options_(options.law_b),
      smoothing_(options.smoothing_iterations),
      pivot_(pivot),
      theta_max_(theta_max),
      jaw_mask_(std::move(jaw_mask)) {
  normals_ = VertexNormals(neutral_, triangles_);
  SmoothNormals(neighbours_, smoothing_, &normals_);
  WarpBasis(neutral_, options_.warp_degree, &fit_, &gradient_);
  for (int l : kJawAngleLandmarks) jaw_angles_.push_back(model.landmarks[l]);
  axis_left_ = model.landmarks[kAxisLeftLandmark];
  axis_right_ = model.landmarks[kAxisRightLandmark];
}

std::vector<Eigen::Matrix3d> LawB::WarpTensors(const Positions& x) const {
  const Eigen::MatrixXd coeffs = fit_ * x.cast<double>();  // [K, 3]
  const LawBOptions& o = options_;
  const double max_angle = o.max_warp_rotation_deg * M_PI / 180.0;
  std::vector<Eigen::Matrix3d> m(gradient_.size());
  for (size_t v = 0; v < gradient_.size(); ++v) {
    const Eigen::Matrix3d j = coeffs.transpose() * gradient_[v];
    // Polar decomposition j = r u, u = sqrt(j^T j).
    const Eigen::Matrix3d u =
        SymmetricFunction(j.transpose() * j,
                          [](double l) { return std::sqrt(std::max(l, 0.0)); });
    const Eigen::AngleAxisd r(Eigen::Matrix3d(j * u.inverse()));
    const Eigen::Matrix3d stretch = SymmetricFunction(u, [&o](double l) {
      return std::clamp(std::pow(std::max(l, 1e-6), o.stretch_exponent),
                        o.min_stretch, o.max_stretch);
    });
    const double angle =
        std::min(max_angle, o.warp_rotation_gain * std::abs(r.angle()));
    m[v] = Eigen::AngleAxisd(std::copysign(angle, r.angle()), r.axis())
               .toRotationMatrix() *
           stretch;
  }
  return m;
}

Eigen::MatrixXd LawB::Jaw(const Positions& x, double jaw_w) const {
  Eigen::MatrixXd out = x.cast<double>();
  if (jaw_w == 0) return out;
  const LawBOptions& o = options_;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  for (int l : jaw_angles_) shift += Row(x, l) - Row(neutral_, l);
  const Eigen::Vector3d pivot =
      pivot_ + o.hinge_gain * shift / static_cast<double>(jaw_angles_.size());
  auto across = [this](const Positions& p) {
    Eigen::Vector3d a = Row(p, axis_right_) - Row(p, axis_left_);
    if (a.x() < 0) a = -a;
    return Eigen::Vector3d(a.normalized());
  };
  const Eigen::Vector3d axis =
      RotateOnto(across(neutral_), across(x), o.axis_tilt_gain,
                 o.max_axis_tilt_deg * M_PI / 180.0) *
      Eigen::Vector3d::UnitX();
  for (int64_t v = 0; v < out.rows(); ++v) {
    const Eigen::Vector3d p = out.row(v).transpose();
    const double m = jaw_mask_[v];
    const Eigen::Vector3d q =
        pivot + Eigen::AngleAxisd(jaw_w * theta_max_ * m, axis) * (p - pivot);
    out.row(v) = q.transpose();
  }
  return out;
}

Eigen::MatrixXd LawB::Bulge(const Positions& x, const Positions& before,
                            const Positions& after) const {
  const size_t num_v = neighbours_.size();
  const LawBOptions& o = options_;
  std::vector<double> h(num_v), lambda(num_v);
  const std::vector<double> a0 = VertexAreas(before, triangles_);
  const std::vector<double> a1 = VertexAreas(after, triangles_);
  for (size_t v = 0; v < num_v; ++v) {
    const int vi = static_cast<int>(v);
    h[v] = (Row(x, vi) - Row(neutral_, vi)).dot(normals_[v]);
    lambda[v] = a0[v] > 0 && a1[v] > 0 ? std::log(a1[v] / a0[v]) : 0.0;
  }
  SmoothScalars(neighbours_, smoothing_, &h);
  SmoothScalars(neighbours_, smoothing_, &lambda);
  std::vector<Eigen::Vector3d> n = VertexNormals(before, triangles_);
  SmoothNormals(neighbours_, smoothing_, &n);
  Eigen::MatrixXd out(static_cast<int64_t>(num_v), 3);
  for (size_t v = 0; v < num_v; ++v) {
    const double t = std::clamp(o.tissue_mm + o.tissue_gain * h[v],
                                o.min_tissue_mm, o.max_tissue_mm);
    const double b = std::clamp(t * (std::exp(-lambda[v]) - 1.0),
                                -o.max_thinning_mm, o.max_bulge_mm);
    out.row(static_cast<int64_t>(v)) = b * n[v].transpose();
  }
  return out;
}

Positions LawB::Apply(const Positions& x, const Eigen::MatrixXd& d,
                      double jaw_w) const {
  const std::vector<Eigen::Matrix3d> m = WarpTensors(x);
  const Eigen::MatrixXd before = Jaw(x, jaw_w);
  Eigen::MatrixXd after = before;
  for (int64_t v = 0; v < after.rows(); ++v) {
    after.row(v) += (m[v] * d.row(v).transpose()).transpose();
  }
  const Eigen::MatrixXd bulge =
      Bulge(x, before.cast<float>(), after.cast<float>());
  return (after + bulge).cast<float>();
}

}  // namespace facetune::ict
