#include "core/data/face_registration.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/topology/normal_detail_basis.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

Eigen::MatrixX3d ToDouble(const Positions& p) { return p.cast<double>(); }

// Centroid, principal axes (columns, by decreasing variance) and RMS radius.
struct Frame {
  Eigen::Vector3d centre;
  Eigen::Matrix3d axes;
  double radius;
};
Frame PrincipalFrame(const Positions& p) {
  const Eigen::MatrixX3d x = ToDouble(p);
  Frame f;
  f.centre = x.colwise().mean().transpose();
  const Eigen::MatrixX3d c = x.rowwise() - f.centre.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(c.transpose() * c);
  f.axes = eig.eigenvectors().rowwise().reverse();  // decreasing
  f.radius = std::sqrt(c.rowwise().squaredNorm().mean());
  return f;
}

// What a template-frame face matches on the user's surface (user frame).
struct Fit {
  Matches match;
  double mean_mm = 0;  // over kept vertices, template mm
  double inliers = 0;  // fraction kept
};
// `points` and their unit `normals` ([n, 3] each, template frame) matched
// through `s`.
Fit MatchPoints(const Positions& points, const Positions& normals,
                const Similarity& s, const NicpTarget& user,
                const NicpOptions& nicp_mm, const Positions& rim_inward = {}) {
  NicpOptions o = nicp_mm;
  o.max_distance = nicp_mm.max_distance * s.scale;  // user units
  o.max_boundary_match_distance = nicp_mm.max_boundary_match_distance * s.scale;
  const Positions turned =
      (normals.cast<double>() * s.rotation.transpose()).cast<float>();
  Fit f;
  const Positions turned_rims =
      rim_inward.rows() == 0
          ? Positions()
          : Positions((rim_inward.cast<double>() * s.rotation.transpose())
                          .cast<float>());
  f.match = MatchToTarget(s.Apply(points), turned, user, o, turned_rims);
  double sum = 0;
  for (int64_t i = 0; i < points.rows(); ++i) {
    if (f.match.weight[i] > 0) {
      sum += std::sqrt(f.match.points[i].squared_distance) / s.scale;
    }
  }
  const double kept = f.match.weight.sum();
  f.inliers = kept / points.rows();
  f.mean_mm = kept > 0 ? sum / kept : INFINITY;
  return f;
}
Fit MatchFace(const Positions& face, const Triangles& triangles,
              const Similarity& s, const NicpTarget& user,
              const NicpOptions& nicp_mm) {
  return MatchPoints(face, VertexNormals(Mesh{face, triangles}), s, user,
                     nicp_mm, RimInward(Mesh{face, triangles}));
}

// The template neutral's vertices the rigid alignment matches: every k-th
// (ICT's order covers the face region by region, so a stride spreads them),
// with their normals. A similarity has 7 unknowns; a few thousand points
// pin it as well as all 6,706 at a fraction of the closest-point queries.
struct RigidSample {
  Positions points;   // [n, 3] mm, template frame
  Positions normals;  // [n, 3] unit
};
RigidSample SampleNeutral(const Mesh& neutral, int max_points) {
  const int64_t v = neutral.num_vertices();
  const int64_t stride =
      std::max<int64_t>(1, (v + max_points - 1) / max_points);
  const Positions normals = VertexNormals(neutral);
  RigidSample r;
  const int64_t n = (v + stride - 1) / stride;
  r.points.resize(n, 3);
  r.normals.resize(n, 3);
  for (int64_t i = 0; i < n; ++i) {
    r.points.row(i) = neutral.positions.row(i * stride);
    r.normals.row(i) = normals.row(i * stride);
  }
  return r;
}

Eigen::MatrixX3d MatchedPoints(const Matches& m) {
  Eigen::MatrixX3d p(m.points.size(), 3);
  for (size_t i = 0; i < m.points.size(); ++i) {
    p.row(i) = m.points[i].point.transpose();
  }
  return p;
}

// Scaled ICP of the sampled template neutral from `s`, `iterations` rounds.
Similarity RefineSimilarity(const RigidSample& neutral, Similarity s,
                            const NicpTarget& user, int iterations,
                            const NicpOptions& nicp, Fit* fit) {
  const Eigen::MatrixX3d from = ToDouble(neutral.points);
  for (int it = 0; it < iterations; ++it) {
    *fit = MatchPoints(neutral.points, neutral.normals, s, user, nicp);
    auto next =
        FitSimilarity(from, MatchedPoints(fit->match), fit->match.weight);
    if (!next.ok()) break;
    s = *next;
  }
  *fit = MatchPoints(neutral.points, neutral.normals, s, user, nicp);
  return s;
}

absl::StatusOr<Similarity> InitialSimilarity(const IctModel& ict,
                                             const Mesh& user,
                                             const NicpTarget& target,
                                             const RegistrationOptions& o) {
  const Mesh& n = ict.neutral;
  const RigidSample sample = SampleNeutral(n, o.alignment_vertices);
  if (o.landmarks.rows() > 0) {
    if (o.landmarks.rows() != static_cast<int64_t>(ict.landmarks.size())) {
      return absl::InvalidArgumentError(
          absl::StrCat("landmarks: ", o.landmarks.rows(), " rows; ICT has ",
                       ict.landmarks.size()));
    }
    Eigen::MatrixX3d from(o.landmarks.rows(), 3);
    Eigen::VectorXd w = Eigen::VectorXd::Zero(o.landmarks.rows());
    for (int64_t k = 0; k < o.landmarks.rows(); ++k) {
      const int v = ict.landmarks[k];
      if (v < 0 || !o.landmarks.row(k).allFinite()) continue;
      from.row(k) = n.positions.row(v).cast<double>();
      w[k] = 1;
    }
    Eigen::MatrixX3d to = o.landmarks;
    for (int64_t k = 0; k < to.rows(); ++k) {
      if (w[k] == 0) to.row(k).setZero();
    }
    ASSIGN_OR_RETURN(Similarity s, FitSimilarity(from, to, w));
    Fit fit;
    return RefineSimilarity(sample, s, target, o.rigid_iterations, o.nicp,
                            &fit);
  }
  const Frame ft = PrincipalFrame(n.positions);
  // The user's frame from the largest component: separate parts (eyeballs,
  // teeth, a shell) would turn its axes.
  const std::vector<int> main_part = LargestComponent(user);
  Positions main_positions(static_cast<int64_t>(main_part.size()), 3);
  for (size_t i = 0; i < main_part.size(); ++i) {
    main_positions.row(static_cast<int64_t>(i)) =
        user.positions.row(main_part[i]);
  }
  const Frame fu = PrincipalFrame(main_positions);
  // Every proper rotation taking the template's axes onto the user's (the
  // 24 orderings and signs: a cropped face's axes may come in another
  // order), a few ICP rounds each; the best few refined fully.
  std::vector<std::pair<double, Similarity>> coarse;
  const int quick = std::min(o.rigid_iterations, 3);
  std::array<int, 3> perm = {0, 1, 2};
  do {
    Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 3; ++i) p(perm[i], i) = 1;
    for (int signs = 0; signs < 8; ++signs) {
      const Eigen::Vector3d d(signs & 1 ? -1 : 1, signs & 2 ? -1 : 1,
                              signs & 4 ? -1 : 1);
      Similarity s;
      s.rotation = fu.axes * p * d.asDiagonal() * ft.axes.transpose();
      if (s.rotation.determinant() < 0) continue;
      s.scale = fu.radius / ft.radius;
      s.translation = fu.centre - s.scale * (s.rotation * ft.centre);
      Fit fit;
      s = RefineSimilarity(sample, s, target, quick, o.nicp, &fit);
      coarse.emplace_back(fit.mean_mm / std::max(fit.inliers, 1e-3), s);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  std::sort(coarse.begin(), coarse.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  Similarity best;
  double best_score = INFINITY;
  for (size_t i = 0; i < std::min<size_t>(3, coarse.size()); ++i) {
    Fit fit;
    const Similarity s = RefineSimilarity(sample, coarse[i].second, target,
                                          o.rigid_iterations, o.nicp, &fit);
    const double score = fit.mean_mm / std::max(fit.inliers, 1e-3);
    if (score < best_score) {
      best_score = score;
      best = s;
    }
  }
  return best;
}

// One Gauss-Newton step of the identity coefficients and a small
// similarity together, point to plane, in the template frame: each kept
// vertex i contributes n_i . (x_i(a) + w x c_i + t + sigma c_i - q_i), with
// x(a) = N + D a, c the current face, q_i its match and n_i the matched
// triangle's normal (so that the fit is not held back by where along the
// surface the closest point happens to be). Ridge on a only, `ridge[j]` on
// a_j. Returns x(a) and the small similarity (applied in the template
// frame).
std::pair<Positions, Similarity> FitIdentityStep(
    const IctModel& ict, const Eigen::MatrixXd& modes, const Positions& current,
    const Eigen::MatrixX3d& targets, const Eigen::MatrixX3d& normals,
    const Eigen::VectorXd& weight, const std::vector<bool>& rim,
    const Eigen::VectorXd& ridge) {
  const int64_t v = ict.neutral.num_vertices();
  const Eigen::MatrixX3d n = ToDouble(ict.neutral.positions);
  const int64_t k = modes.cols();
  const int64_t u = k + 7;  // a, w (3), t (3), sigma
  // A rim match holds its vertex along the surface too: point to point,
  // one row per axis.
  const auto rows_of = [&](int64_t i) {
    return weight[i] <= 0 ? 0 : (rim[static_cast<size_t>(i)] ? 3 : 1);
  };
  int64_t m = 0;
  for (int64_t i = 0; i < v; ++i) m += rows_of(i);
  // One row per kept direction; the normal equations by one product (GEMM).
  Eigen::MatrixXd a(m, u);
  Eigen::VectorXd b(m);
  for (int64_t i = 0, r = 0; i < v; ++i) {
    const Eigen::Vector3d ci = current.row(i).transpose().cast<double>();
    for (int d = 0; d < rows_of(i); ++d, ++r) {
      const Eigen::Vector3d ni = rows_of(i) == 3
                                     ? Eigen::Vector3d::Unit(d)
                                     : Eigen::Vector3d(normals.row(i));
      a.row(r).head(k) = ni.transpose() * modes.middleRows(3 * i, 3);
      // n.(w x c) = w.(c x n)
      a.row(r).segment<3>(k) = ci.cross(ni).transpose();
      a.row(r).segment<3>(k + 3) = ni.transpose();
      a(r, k + 6) = ni.dot(ci);
      // The linearized model at a: x(a) replaces c in the translation terms.
      b[r] = ni.dot(targets.row(i).transpose() - n.row(i).transpose());
    }
  }
  Eigen::MatrixXd ata = a.transpose() * a;
  ata.topLeftCorner(k, k).diagonal() += ridge;
  const Eigen::VectorXd atb = a.transpose() * b;
  const Eigen::VectorXd z = ata.ldlt().solve(atb);
  const Eigen::VectorXd x = modes * z.head(k);
  Positions face(v, 3);
  for (int64_t i = 0; i < v; ++i) {
    face.row(i) = (n.row(i) + x.segment<3>(3 * i).transpose()).cast<float>();
  }
  Similarity step;
  const Eigen::Vector3d w = z.segment<3>(k);
  step.rotation =
      Eigen::AngleAxisd(w.norm(), w.norm() > 0 ? Eigen::Vector3d(w.normalized())
                                               : Eigen::Vector3d::UnitX())
          .toRotationMatrix();
  step.translation = z.segment<3>(k + 3);
  step.scale = 1.0 + z[k + 6];
  return {face, step};
}

// The first k identity modes, [3 V, k] float64.
Eigen::MatrixXd IdentityModes(const IctModel& ict, int k) {
  const int64_t v = ict.neutral.num_vertices();
  Eigen::MatrixXd modes(3 * v, k);
  for (int j = 0; j < k; ++j) {
    modes.col(j) =
        Eigen::Map<const Eigen::VectorXf>(ict.identity_modes[j].data(), 3 * v)
            .cast<double>();
  }
  return modes;
}

// Step 2: `modes` and the similarity fitted together, `iterations` rounds of
// closest points from `face`; `s` is updated.
Positions FitPrior(const IctModel& ict, const NicpTarget& user_target,
                   const NicpOptions& nicp, const Eigen::MatrixXd& modes,
                   const Eigen::VectorXd& ridge, int iterations, Positions face,
                   Similarity* s) {
  const Mesh& n = ict.neutral;
  const int64_t v = n.num_vertices();
  for (int it = 0; it < iterations; ++it) {
    const Fit fit = MatchFace(face, n.triangles, *s, user_target, nicp);
    const Eigen::MatrixX3d p = MatchedPoints(fit.match);
    // The matches and their normals in the template frame.
    Eigen::MatrixX3d q(v, 3), qn(v, 3);
    const Similarity inv = s->Inverse();
    for (int64_t i = 0; i < v; ++i) {
      q.row(i) = inv.Apply(Eigen::Vector3d(p.row(i).transpose())).transpose();
      qn.row(i) =
          (inv.rotation * user_target.face_normals[fit.match.points[i].face])
              .transpose();
    }
    auto [next, step] = FitIdentityStep(ict, modes, face, q, qn,
                                        fit.match.weight, fit.match.rim, ridge);
    // The step moves the face within the template frame; the frame follows
    // so that the face stays in the template's place.
    face = std::move(next);
    *s = s->Compose(step);
  }
  return face;
}

// Step 2b: the identity modes again with smooth normal detail beside them,
// from the prior's face; `s` is updated.
absl::StatusOr<Positions> FitDetail(const IctModel& ict,
                                    const NicpTarget& user_target,
                                    const RegistrationOptions& o,
                                    const Eigen::MatrixXd& identity,
                                    Positions face, Similarity* s) {
  ASSIGN_OR_RETURN(
      const Eigen::MatrixXd detail,
      NormalDetailBasis(ict.neutral, o.detail_functions, o.detail_sd_mm));
  const int64_t k = identity.cols();
  Eigen::MatrixXd modes(identity.rows(), k + detail.cols());
  modes << identity, detail;
  Eigen::VectorXd ridge(modes.cols());
  ridge.head(k).setConstant(o.detail_identity_ridge);
  ridge.tail(detail.cols()).setConstant(o.detail_ridge);
  return FitPrior(ict, user_target, o.nicp, modes, ridge, o.detail_iterations,
                  std::move(face), s);
}

// The inlier fraction and residuals of the final face on the target.
void Residuals(const Positions& face, const Triangles& triangles,
               const NicpTarget& target, const NicpOptions& nicp,
               Registration* r) {
  const Matches m =
      MatchToTarget(face, VertexNormals(Mesh{face, triangles}), target, nicp,
                    RimInward(Mesh{face, triangles}));
  std::vector<double> d;
  for (int64_t i = 0; i < face.rows(); ++i) {
    if (m.weight[i] > 0) d.push_back(std::sqrt(m.points[i].squared_distance));
  }
  r->inlier_fraction = static_cast<double>(d.size()) / face.rows();
  if (d.empty()) return;
  double sum = 0;
  for (const double x : d) sum += x;
  r->residual_mean_mm = sum / d.size();
  std::nth_element(d.begin(), d.begin() + (d.size() * 95) / 100, d.end());
  r->residual_p95_mm = d[(d.size() * 95) / 100];
}

absl::Status CheckUser(const Mesh& user) {
  if (user.num_faces() == 0 || user.num_vertices() < 3) {
    return absl::InvalidArgumentError(
        "the user mesh needs triangles (a point cloud cannot be registered)");
  }
  if (!user.positions.allFinite()) {
    return absl::InvalidArgumentError(
        "the user mesh has a non-finite position");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<Registration> RegisterFace(const IctModel& ict, const Mesh& user,
                                          const RegistrationOptions& o) {
  RETURN_IF_ERROR(CheckUser(user));
  if (o.alignment_vertices < 16) {
    return absl::InvalidArgumentError(
        absl::StrCat("alignment_vertices is ", o.alignment_vertices,
                     "; the alignment needs at least 16"));
  }
  const Mesh& n = ict.neutral;
  Registration r;
  auto t = Clock::now();
  const NicpTarget user_target(user);
  ASSIGN_OR_RETURN(Similarity s, InitialSimilarity(ict, user, user_target, o));
  r.seconds_alignment = Since(t);

  t = Clock::now();
  const int k = std::min<int>(o.identity_modes, ict.identity_modes.size());
  const Eigen::MatrixXd identity = IdentityModes(ict, k);
  Positions face = FitPrior(ict, user_target, o.nicp, identity,
                            Eigen::VectorXd::Constant(k, o.identity_ridge),
                            o.identity_iterations, n.positions, &s);
  r.prior_residual_mm =
      MatchFace(face, n.triangles, s, user_target, o.nicp).mean_mm;
  if (!(r.prior_residual_mm <= o.max_prior_residual_mm)) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "the mesh does not look like a face: the ICT identity model fits it "
        "with a mean residual of %.2f mm (at most %.2f mm)",
        r.prior_residual_mm, o.max_prior_residual_mm));
  }
  if (o.detail_functions > 0) {
    ASSIGN_OR_RETURN(
        face, FitDetail(ict, user_target, o, identity, std::move(face), &s));
  }
  r.seconds_identity = Since(t);

  t = Clock::now();
  Mesh user_t = user;
  user_t.positions = s.Inverse().Apply(user.positions);
  const NicpTarget target_t(user_t);
  ASSIGN_OR_RETURN(r.face,
                   NonRigidIcp(Mesh{face, n.triangles}, target_t, o.nicp));
  r.seconds_nicp = Since(t);

  r.to_user = s;
  Residuals(r.face, n.triangles, target_t, o.nicp, &r);
  if (r.inlier_fraction < o.min_inlier_fraction ||
      r.residual_mean_mm > o.max_mean_residual_mm) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "the template does not fit this mesh as a face: %.0f%% of its "
        "vertices found the surface (at least %.0f%% needed), mean residual "
        "%.3f mm (at most %.3f mm)",
        100 * r.inlier_fraction, 100 * o.min_inlier_fraction,
        r.residual_mean_mm, o.max_mean_residual_mm));
  }
  const TriangleTree registered(Mesh{r.face, n.triangles});
  r.user_to_template.reserve(user.num_vertices());
  for (int64_t i = 0; i < user.num_vertices(); ++i) {
    r.user_to_template.push_back(
        registered.Closest(user_t.positions.row(i).transpose().cast<double>()));
  }
  return r;
}

}  // namespace facetune
