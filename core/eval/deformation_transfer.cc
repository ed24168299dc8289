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

// The InvalidArgument checks of Create on the target and the options.
absl::Status CheckTarget(const Mesh& target_reference,
                         const DeformationTransferOptions& options) {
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
  return absl::OkStatus();
}

// The non-degenerate triangles of the target reference.
struct KeptTriangles {
  Triangles triangles;                          // [K, 3]
  std::vector<Eigen::Matrix3d> inverse_frames;  // V_r^-1 per kept triangle
  std::vector<double> areas;                    // per kept triangle
};

KeptTriangles KeepNonDegenerate(const Mesh& target_reference,
                                double degenerate_tolerance) {
  const Triangles& triangles = target_reference.triangles;
  KeptTriangles out;
  std::vector<int64_t> kept;
  for (int64_t f = 0; f < triangles.rows(); ++f) {
    const Eigen::Matrix3d frame =
        Frame(Row(target_reference.positions, triangles(f, 0)),
              Row(target_reference.positions, triangles(f, 1)),
              Row(target_reference.positions, triangles(f, 2)));
    if (IsDegenerate(frame, degenerate_tolerance)) continue;
    kept.push_back(f);
    out.inverse_frames.push_back(frame.inverse());
    out.areas.push_back(frame.col(0).cross(frame.col(1)).norm() / 2);
  }
  const int64_t num_kept = static_cast<int64_t>(kept.size());
  out.triangles.resize(num_kept, 3);
  for (int64_t r = 0; r < num_kept; ++r) {
    out.triangles.row(r) = triangles.row(kept[r]);
  }
  return out;
}

// sqrt(w_r) per kept triangle: 1, or sqrt(area / mean area).
Eigen::VectorXd RowWeights(const std::vector<double>& areas,
                           bool area_weighted) {
  const int64_t num_kept = static_cast<int64_t>(areas.size());
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(num_kept);
  if (area_weighted) {
    const double mean_area =
        std::accumulate(areas.begin(), areas.end(), 0.0) / num_kept;
    for (int64_t r = 0; r < num_kept; ++r) {
      weights[r] = std::sqrt(areas[r] / mean_area);
    }
  }
  return weights;
}

// The connected components over the kept triangles and the numbering of the
// free vertices among the unknowns.
struct VertexNumbering {
  std::vector<int32_t> column;     // column, kFixed or kUnconstrained
  std::vector<int32_t> component;  // in [0, num_components), or -1
  int num_components = 0;
  int64_t num_free_vertices = 0;
};

// The lowest vertex of each component is held fixed; vertices in no kept
// triangle are unconstrained.
VertexNumbering NumberVertices(const Triangles& kept, int64_t num_vertices) {
  std::vector<int32_t> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<bool> used(num_vertices, false);
  for (int64_t r = 0; r < kept.rows(); ++r) {
    for (int k = 0; k < 3; ++k) used[kept(r, k)] = true;
    for (int k = 1; k < 3; ++k) {
      const int32_t a = FindRoot(parent, kept(r, 0));
      const int32_t b = FindRoot(parent, kept(r, k));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  VertexNumbering out;
  out.column.assign(num_vertices, kUnconstrained);
  out.component.assign(num_vertices, -1);
  std::vector<int32_t> root_component(num_vertices, -1);
  int32_t next_column = 0;
  for (int32_t v = 0; v < num_vertices; ++v) {
    if (!used[v]) continue;
    const int32_t root = FindRoot(parent, v);
    if (root_component[root] < 0) {
      // v is the lowest used vertex of its component (roots are minima, and
      // vertices are visited in increasing order).
      root_component[root] = out.num_components++;
      out.column[v] = kFixed;
    } else {
      out.column[v] = next_column++;
    }
    out.component[v] = root_component[root];
  }
  out.num_free_vertices = next_column;
  return out;
}

// A (3K x unknowns) and the fixed vertices' contribution to A x ([3K, 3]):
// row 3r + c holds column c of T_r(x) for one coordinate:
// T_r = [x2 - x1, x3 - x1, x4 - x1] V_r^-1.
struct GradientSystem {
  Eigen::SparseMatrix<double> a;
  Eigen::MatrixXd fixed_rhs;
};

GradientSystem BuildGradientSystem(
    const KeptTriangles& kept, const Eigen::VectorXd& row_weights,
    const VertexNumbering& numbering,
    const Eigen::Matrix<double, Eigen::Dynamic, 3>& target) {
  const int64_t num_kept = kept.triangles.rows();
  const int64_t num_free_vertices = numbering.num_free_vertices;
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(12 * num_kept);
  GradientSystem out;
  out.fixed_rhs = Eigen::MatrixXd::Zero(3 * num_kept, 3);
  for (int64_t r = 0; r < num_kept; ++r) {
    const Eigen::Matrix3d& inv = kept.inverse_frames[r];
    const double w = row_weights[r];
    for (int c = 0; c < 3; ++c) {
      const int64_t row = 3 * r + c;
      const double coef[4] = {-(inv(0, c) + inv(1, c) + inv(2, c)), inv(0, c),
                              inv(1, c), inv(2, c)};
      for (int k = 0; k < 3; ++k) {
        const int32_t v = kept.triangles(r, k);
        const int32_t col = numbering.column[v];
        if (col >= 0) {
          entries.emplace_back(row, col, w * coef[k]);
        } else {
          out.fixed_rhs.row(row) += w * coef[k] * target.row(v);
        }
      }
      entries.emplace_back(row, num_free_vertices + r, w * coef[3]);
    }
  }
  out.a.resize(3 * num_kept, num_free_vertices + num_kept);
  out.a.setFromTriplets(entries.begin(), entries.end());
  return out;
}

}  // namespace

struct DeformationTransfer::Solver {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

struct DeformationTransfer::ComponentSums {
  // Over the component's kept triangles: sum of area * Q_r, and the area.
  Eigen::Matrix3d gradient = Eigen::Matrix3d::Zero();
  double area = 0;
  // Over its solved and fixed vertices: the solution, the target reference,
  // the source reference and the source's motion, and their count.
  Vec3 result = Vec3::Zero();
  Vec3 target = Vec3::Zero();
  Vec3 source = Vec3::Zero();
  Vec3 motion = Vec3::Zero();
  int64_t count = 0;

  // The translation that takes the component's centroid where the source's
  // motion, extended affinely from the source component's centroid with its
  // mean gradient, takes the target component's centroid.
  Vec3 CentroidShift() const {
    const double n = static_cast<double>(count);
    const Vec3 source_centroid = source / n;
    const Vec3 target_centroid = target / n;
    const Eigen::Matrix3d mean_gradient = gradient / area;
    const Vec3 wanted = source_centroid + motion / n +
                        mean_gradient * (target_centroid - source_centroid);
    return wanted - result / n;
  }
};

DeformationTransfer::DeformationTransfer(DeformationTransfer&&) noexcept =
    default;
DeformationTransfer& DeformationTransfer::operator=(
    DeformationTransfer&&) noexcept = default;
DeformationTransfer::~DeformationTransfer() = default;

absl::StatusOr<DeformationTransfer> DeformationTransfer::Create(
    const Mesh& target_reference, const Options& options) {
  if (absl::Status valid = CheckTarget(target_reference, options);
      !valid.ok()) {
    return valid;
  }
  const int64_t num_vertices = target_reference.num_vertices();
  DeformationTransfer dt;
  dt.num_vertices_ = num_vertices;
  dt.options_ = options;
  dt.target_ = target_reference.positions.cast<double>();

  KeptTriangles kept =
      KeepNonDegenerate(target_reference, options.degenerate_tolerance);
  const int64_t num_kept = kept.triangles.rows();
  dt.num_skipped_ = target_reference.triangles.rows() - num_kept;
  if (num_kept == 0) {
    return absl::InvalidArgumentError(
        "DeformationTransfer: target has no non-degenerate triangle");
  }
  dt.row_weights_ = RowWeights(kept.areas, options.area_weighted);

  VertexNumbering numbering = NumberVertices(kept.triangles, num_vertices);
  dt.num_components_ = numbering.num_components;
  dt.num_unknowns_ = numbering.num_free_vertices + num_kept;

  GradientSystem system =
      BuildGradientSystem(kept, dt.row_weights_, numbering, dt.target_);
  dt.fixed_rhs_ = std::move(system.fixed_rhs);
  dt.a_transpose_ = system.a.transpose();
  const Eigen::SparseMatrix<double> normal = dt.a_transpose_ * system.a;
  dt.solver_ = std::make_unique<Solver>();
  dt.solver_->ldlt.compute(normal);
  if (dt.solver_->ldlt.info() != Eigen::Success) {
    return absl::InternalError(
        "DeformationTransfer: factorising the normal equations failed");
  }
  dt.kept_triangles_ = std::move(kept.triangles);
  dt.kept_areas_ = std::move(kept.areas);
  dt.vertex_column_ = std::move(numbering.column);
  dt.vertex_component_ = std::move(numbering.component);
  return dt;
}

Eigen::MatrixXd DeformationTransfer::SourceGradients(
    const Positions& source_reference, const Positions& source_deformed,
    std::vector<ComponentSums>* sums) const {
  const int64_t num_kept = kept_triangles_.rows();
  Eigen::MatrixXd q(3 * num_kept, 3);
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
    ComponentSums& c = (*sums)[vertex_component_[i0]];
    c.gradient += kept_areas_[r] * gradient;
    c.area += kept_areas_[r];
  }
  return q;
}

Eigen::Matrix<double, Eigen::Dynamic, 3> DeformationTransfer::Assemble(
    const Eigen::MatrixXd& x, const Positions& source_reference,
    const Positions& source_deformed, std::vector<ComponentSums>* sums) const {
  Eigen::Matrix<double, Eigen::Dynamic, 3> result(num_vertices_, 3);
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
    ComponentSums& c = (*sums)[vertex_component_[v]];
    c.result += result.row(v).transpose();
    c.target += target_.row(v).transpose();
    c.source += Row(source_reference, i);
    c.motion += motion;
    ++c.count;
  }
  return result;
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
  std::vector<ComponentSums> sums(num_components_);
  const Eigen::MatrixXd q =
      SourceGradients(source_reference, source_deformed, &sums);
  const Eigen::MatrixXd x =
      solver_->ldlt.solve(a_transpose_ * (q - fixed_rhs_));
  Eigen::Matrix<double, Eigen::Dynamic, 3> result =
      Assemble(x, source_reference, source_deformed, &sums);
  std::vector<Vec3> shift(num_components_);
  for (int c = 0; c < num_components_; ++c) shift[c] = sums[c].CentroidShift();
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
