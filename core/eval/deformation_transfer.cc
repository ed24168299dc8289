#include "core/eval/deformation_transfer.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <numeric>
#include <utility>

#include "absl/strings/str_cat.h"

namespace facetune {
namespace {

constexpr int32_t kFixed = -1;
constexpr int32_t kUnconstrained = -2;

using Vec3 = Eigen::Vector3d;

// The frame [v2 - v1, v3 - v1, v4 - v1] of a triangle, with the 4th-vertex
// offset n / sqrt(|n|) (0 when n = 0, the formula's limit).
Eigen::Matrix3d Frame(const Vec3& v1, const Vec3& v2, const Vec3& v3) {
  Eigen::Matrix3d frame;
  frame.col(0) = v2 - v1;
  frame.col(1) = v3 - v1;
  const Vec3 n = frame.col(0).cross(frame.col(1));
  const double len = n.norm();
  frame.col(2) = len > 0 ? Vec3(n / std::sqrt(len)) : Vec3::Zero();
  return frame;
}

bool IsDegenerate(const Eigen::Matrix3d& frame, double tolerance) {
  if (!frame.allFinite()) return true;
  const double cross = frame.col(0).cross(frame.col(1)).norm();
  const double scale =
      std::max(frame.col(0).squaredNorm(), frame.col(1).squaredNorm());
  return !(cross > tolerance * scale) || cross == 0;
}

Vec3 Row(const Positions& p, int32_t v) {
  return p.row(v).transpose().cast<double>();
}

int32_t FindRoot(std::vector<int32_t>& parent, int32_t v) {
  while (parent[v] != v) {
    parent[v] = parent[parent[v]];
    v = parent[v];
  }
  return v;
}

}  // namespace

struct DeformationTransfer::Solver {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

DeformationTransfer::DeformationTransfer(DeformationTransfer&&) noexcept =
    default;
DeformationTransfer& DeformationTransfer::operator=(
    DeformationTransfer&&) noexcept = default;
DeformationTransfer::~DeformationTransfer() = default;

absl::StatusOr<DeformationTransfer> DeformationTransfer::Create(
    const Mesh& target_reference, const Options& options) {
  const int64_t num_vertices = target_reference.num_vertices();
  if (num_vertices < 1 || num_vertices >= (int64_t{1} << 30)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "DeformationTransfer: target has ", num_vertices, " vertices"));
  }
  if (!target_reference.positions.allFinite()) {
    return absl::InvalidArgumentError(
        "DeformationTransfer: target has non-finite positions");
  }
  if (!(options.degenerate_tolerance >= 0)) {
    return absl::InvalidArgumentError(
        "DeformationTransfer: degenerate_tolerance must be >= 0");
  }
  const Triangles& triangles = target_reference.triangles;
  if (triangles.size() > 0 &&
      (triangles.minCoeff() < 0 || triangles.maxCoeff() >= num_vertices)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "DeformationTransfer: triangle index outside [0, ", num_vertices, ")"));
  }

  DeformationTransfer dt;
  dt.num_vertices_ = num_vertices;
  dt.options_ = options;
  dt.target_ = target_reference.positions.cast<double>();

  // Kept triangles and the inverses of their reference frames.
  std::vector<int64_t> kept;
  std::vector<Eigen::Matrix3d> inverse_frames;
  for (int64_t f = 0; f < triangles.rows(); ++f) {
    const Eigen::Matrix3d frame =
        Frame(Row(target_reference.positions, triangles(f, 0)),
              Row(target_reference.positions, triangles(f, 1)),
              Row(target_reference.positions, triangles(f, 2)));
    if (IsDegenerate(frame, options.degenerate_tolerance)) continue;
    kept.push_back(f);
    inverse_frames.push_back(frame.inverse());
    dt.kept_areas_.push_back(frame.col(0).cross(frame.col(1)).norm() / 2);
  }
  const int64_t num_kept = static_cast<int64_t>(kept.size());
  dt.num_skipped_ = triangles.rows() - num_kept;
  if (num_kept == 0) {
    return absl::InvalidArgumentError(
        "DeformationTransfer: target has no non-degenerate triangle");
  }
  dt.kept_triangles_.resize(num_kept, 3);
  for (int64_t r = 0; r < num_kept; ++r) {
    dt.kept_triangles_.row(r) = triangles.row(kept[r]);
  }
  dt.row_weights_ = Eigen::VectorXd::Ones(num_kept);
  if (options.area_weighted) {
    const double mean_area =
        std::accumulate(dt.kept_areas_.begin(), dt.kept_areas_.end(), 0.0) /
        num_kept;
    for (int64_t r = 0; r < num_kept; ++r) {
      dt.row_weights_[r] = std::sqrt(dt.kept_areas_[r] / mean_area);
    }
  }

  // Connected components over kept triangles; the lowest vertex of each is
  // held fixed.
  std::vector<int32_t> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<bool> used(num_vertices, false);
  for (int64_t r = 0; r < num_kept; ++r) {
    for (int k = 0; k < 3; ++k) used[dt.kept_triangles_(r, k)] = true;
    for (int k = 1; k < 3; ++k) {
      const int32_t a = FindRoot(parent, dt.kept_triangles_(r, 0));
      const int32_t b = FindRoot(parent, dt.kept_triangles_(r, k));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  dt.vertex_column_.assign(num_vertices, kUnconstrained);
  dt.vertex_component_.assign(num_vertices, -1);
  std::vector<int32_t> root_component(num_vertices, -1);
  int32_t next_column = 0;
  for (int32_t v = 0; v < num_vertices; ++v) {
    if (!used[v]) continue;
    const int32_t root = FindRoot(parent, v);
    if (root_component[root] < 0) {
      // v is the lowest used vertex of its component (roots are minima, and
      // vertices are visited in increasing order).
      root_component[root] = dt.num_components_++;
      dt.vertex_column_[v] = kFixed;
    } else {
      dt.vertex_column_[v] = next_column++;
    }
    dt.vertex_component_[v] = root_component[root];
  }
  const int64_t num_free_vertices = next_column;
  dt.num_unknowns_ = num_free_vertices + num_kept;

  // A (3K x unknowns): row 3r + c holds column c of T_r(x) for one
  // coordinate: T_r = [x2 - x1, x3 - x1, x4 - x1] V_r^-1.
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(12 * num_kept);
  dt.fixed_rhs_ = Eigen::MatrixXd::Zero(3 * num_kept, 3);
  for (int64_t r = 0; r < num_kept; ++r) {
    const Eigen::Matrix3d& inv = inverse_frames[r];
    const double w = dt.row_weights_[r];
    for (int c = 0; c < 3; ++c) {
      const int64_t row = 3 * r + c;
      const double coef[4] = {-(inv(0, c) + inv(1, c) + inv(2, c)), inv(0, c),
                              inv(1, c), inv(2, c)};
      for (int k = 0; k < 3; ++k) {
        const int32_t v = dt.kept_triangles_(r, k);
        const int32_t col = dt.vertex_column_[v];
        if (col >= 0) {
          entries.emplace_back(row, col, w * coef[k]);
        } else {
          dt.fixed_rhs_.row(row) += w * coef[k] * dt.target_.row(v);
        }
      }
      entries.emplace_back(row, num_free_vertices + r, w * coef[3]);
    }
  }
  Eigen::SparseMatrix<double> a(3 * num_kept, dt.num_unknowns_);
  a.setFromTriplets(entries.begin(), entries.end());
  dt.a_transpose_ = a.transpose();
  const Eigen::SparseMatrix<double> normal = dt.a_transpose_ * a;
  dt.solver_ = std::make_unique<Solver>();
  dt.solver_->ldlt.compute(normal);
  if (dt.solver_->ldlt.info() != Eigen::Success) {
    return absl::InternalError(
        "DeformationTransfer: factorising the normal equations failed");
  }
  return dt;
}

absl::StatusOr<Positions> DeformationTransfer::Transfer(
    const Positions& source_reference, const Positions& source_deformed) const {
  if (source_reference.rows() != num_vertices_ ||
      source_deformed.rows() != num_vertices_) {
    return absl::InvalidArgumentError(absl::StrCat(
        "DeformationTransfer: source has ", source_reference.rows(), " and ",
        source_deformed.rows(), " vertices, target ", num_vertices_));
  }
  if (!source_reference.allFinite() || !source_deformed.allFinite()) {
    return absl::InvalidArgumentError(
        "DeformationTransfer: source has non-finite positions");
  }
  // Right-hand side: the source gradients, row 3r + c = column c of Q_r.
  // Also the area-weighted mean gradient of each component.
  const int64_t num_kept = kept_triangles_.rows();
  Eigen::MatrixXd q(3 * num_kept, 3);
  std::vector<Eigen::Matrix3d> mean_gradient(num_components_,
                                             Eigen::Matrix3d::Zero());
  std::vector<double> component_area(num_components_, 0.0);
  for (int64_t r = 0; r < num_kept; ++r) {
    const int32_t i0 = kept_triangles_(r, 0);
    const int32_t i1 = kept_triangles_(r, 1);
    const int32_t i2 = kept_triangles_(r, 2);
    const Eigen::Matrix3d frame0 =
        Frame(Row(source_reference, i0), Row(source_reference, i1),
              Row(source_reference, i2));
    Eigen::Matrix3d gradient = Eigen::Matrix3d::Identity();
    if (!IsDegenerate(frame0, options_.degenerate_tolerance)) {
      gradient = Frame(Row(source_deformed, i0), Row(source_deformed, i1),
                       Row(source_deformed, i2)) *
                 frame0.inverse();
    }
    // q(3r + c, k) = Q_r(k, c).
    q.middleRows<3>(3 * r) = row_weights_[r] * gradient.transpose();
    const int32_t c = vertex_component_[i0];
    mean_gradient[c] += kept_areas_[r] * gradient;
    component_area[c] += kept_areas_[r];
  }
  const Eigen::MatrixXd x =
      solver_->ldlt.solve(a_transpose_ * (q - fixed_rhs_));

  // Assemble, and sum per component: the solution, the target reference
  // and the source's reference and motion.
  Eigen::Matrix<double, Eigen::Dynamic, 3> result(num_vertices_, 3);
  std::vector<Vec3> sum_result(num_components_, Vec3::Zero());
  std::vector<Vec3> sum_target(num_components_, Vec3::Zero());
  std::vector<Vec3> sum_source(num_components_, Vec3::Zero());
  std::vector<Vec3> sum_motion(num_components_, Vec3::Zero());
  std::vector<int64_t> count(num_components_, 0);
  for (int64_t v = 0; v < num_vertices_; ++v) {
    const int32_t i = static_cast<int32_t>(v);
    const int32_t col = vertex_column_[v];
    const Vec3 motion = Row(source_deformed, i) - Row(source_reference, i);
    if (col >= 0) {
      result.row(v) = x.row(col);
    } else if (col == kFixed) {
      result.row(v) = target_.row(v);
    } else {  // unconstrained: offset copy
      result.row(v) = target_.row(v) + motion.transpose();
      continue;
    }
    const int32_t c = vertex_component_[v];
    sum_result[c] += result.row(v).transpose();
    sum_target[c] += target_.row(v).transpose();
    sum_source[c] += Row(source_reference, i);
    sum_motion[c] += motion;
    ++count[c];
  }
  // Each component's centroid goes where the source's motion, extended
  // affinely from the source component's centroid with its mean gradient,
  // takes the target component's centroid.
  std::vector<Vec3> shift(num_components_);
  for (int c = 0; c < num_components_; ++c) {
    const double n = static_cast<double>(count[c]);
    const Vec3 source_centroid = sum_source[c] / n;
    const Vec3 target_centroid = sum_target[c] / n;
    const Eigen::Matrix3d gradient = mean_gradient[c] / component_area[c];
    const Vec3 wanted = source_centroid + sum_motion[c] / n +
                        gradient * (target_centroid - source_centroid);
    shift[c] = wanted - sum_result[c] / n;
  }
  for (int64_t v = 0; v < num_vertices_; ++v) {
    const int32_t c = vertex_component_[v];
    if (c >= 0 && vertex_column_[v] != kUnconstrained) {
      result.row(v) += shift[c].transpose();
    }
  }
  if (!result.allFinite()) {
    return absl::InternalError("DeformationTransfer: solve gave non-finite");
  }
  return Positions(result.cast<float>());
}

}  // namespace facetune
