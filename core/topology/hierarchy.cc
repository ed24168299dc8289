#include "core/topology/hierarchy.h"

// clang-format off
// QuadricT.hh needs vector_traits, which the mesh headers bring in first.
#include "core/topology/openmesh_internal.h"
#include <OpenMesh/Core/Geometry/QuadricT.hh>
// clang-format on
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModBaseT.hh>
#include <algorithm>
#include <cmath>
#include <exception>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/topology/closest_point.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

using topology_internal::HalfedgeMesh;

// CoMA's vertex quadrics: the sum of the unit-normal plane quadrics of the
// faces around a vertex, not weighted by area (mesh_sampling.py's
// vertex_quadrics). Collapsing v0 into v1 costs (Q0 + Q1)(p1); p1 stays.
template <class MeshT>
class ComaQuadricT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(ComaQuadricT, MeshT, ComaQuadric);

  explicit ComaQuadricT(MeshT& mesh) : Base(mesh, /*is_binary=*/false) {
    Base::mesh().add_property(quadrics_);
  }
  ~ComaQuadricT() override { Base::mesh().remove_property(quadrics_); }

  void initialize() override {
    MeshT& m = Base::mesh();
    for (auto v : m.vertices()) m.property(quadrics_, v).clear();
    for (auto f : m.faces()) {
      auto fv = m.fv_iter(f);
      const auto v0 = *fv;
      const auto v1 = *++fv;
      const auto v2 = *++fv;
      const OpenMesh::Vec3d p0 = m.point(v0);
      OpenMesh::Vec3d n = (m.point(v1) - p0) % (m.point(v2) - p0);
      const double len = n.norm();
      if (!(len > 0)) continue;  // zero-area face: no plane
      n /= len;
      const OpenMesh::Geometry::Quadricd q(n[0], n[1], n[2], -(n | p0));
      m.property(quadrics_, v0) += q;
      m.property(quadrics_, v1) += q;
      m.property(quadrics_, v2) += q;
    }
  }

  float collapse_priority(const CollapseInfo& ci) override {
    OpenMesh::Geometry::Quadricd q = Base::mesh().property(quadrics_, ci.v0);
    q += Base::mesh().property(quadrics_, ci.v1);
    // Exact arithmetic gives >= 0; keep rounding from making it "illegal".
    return static_cast<float>(std::max(0.0, q(ci.p1)));
  }

  void postprocess_collapse(const CollapseInfo& ci) override {
    Base::mesh().property(quadrics_, ci.v1) +=
        Base::mesh().property(quadrics_, ci.v0);
  }

 private:
  OpenMesh::VPropHandleT<OpenMesh::Geometry::Quadricd> quadrics_;
};

// Rejects a collapse that would turn a face around it by more than the
// limit from the normal that face had in the finer level (not just from its
// current normal, so rotations cannot add up over many collapses), or would
// make a face degenerate.
template <class MeshT>
class OriginalNormalT : public OpenMesh::Decimater::ModBaseT<MeshT> {
 public:
  DECIMATING_MODULE(OriginalNormalT, MeshT, OriginalNormal);

  explicit OriginalNormalT(MeshT& mesh) : Base(mesh, /*is_binary=*/true) {
    Base::mesh().add_property(original_);
  }
  ~OriginalNormalT() override { Base::mesh().remove_property(original_); }

  void set_max_deviation_degrees(double degrees) {
    constexpr double kPi = 3.14159265358979323846;
    min_cos_ = std::cos(degrees * kPi / 180.0);
  }

  void initialize() override {
    MeshT& m = Base::mesh();
    for (auto f : m.faces()) m.property(original_, f) = Normal(f);
  }

  float collapse_priority(const CollapseInfo& ci) override {
    MeshT& m = Base::mesh();
    m.set_point(ci.v0, ci.p1);  // simulate the collapse
    bool legal = true;
    for (auto f : m.vf_range(ci.v0)) {
      if (f == ci.fl || f == ci.fr) continue;
      const OpenMesh::Vec3d n = Normal(f);
      const OpenMesh::Vec3d& n0 = m.property(original_, f);
      if (n.sqrnorm() == 0 ||
          (n0.sqrnorm() > 0 && OpenMesh::dot(n, n0) <= min_cos_)) {
        legal = false;
        break;
      }
    }
    m.set_point(ci.v0, ci.p0);
    return legal ? Base::LEGAL_COLLAPSE : Base::ILLEGAL_COLLAPSE;
  }

 private:
  // Unit normal, or zero for a zero-area face.
  OpenMesh::Vec3d Normal(typename MeshT::FaceHandle f) {
    const MeshT& m = Base::mesh();
    auto fv = m.cfv_iter(f);
    const OpenMesh::Vec3d p0 = m.point(*fv);
    const OpenMesh::Vec3d p1 = m.point(*++fv);
    const OpenMesh::Vec3d p2 = m.point(*++fv);
    OpenMesh::Vec3d n = (p1 - p0) % (p2 - p0);
    const double len = n.norm();
    return len > 0 ? n / len : OpenMesh::Vec3d(0, 0, 0);
  }

  OpenMesh::FPropHandleT<OpenMesh::Vec3d> original_;
  double min_cos_ = 0;
};

using Decimater = OpenMesh::Decimater::DecimaterT<HalfedgeMesh>;
using QuadricModule = ComaQuadricT<HalfedgeMesh>;
using NormalModule = OriginalNormalT<HalfedgeMesh>;

// Down selects the survivors; up maps survivors exactly and every other
// vertex to its closest point on the coarse mesh.
void FillOperators(const Mesh& fine, HierarchyLevel* level_ptr) {
  HierarchyLevel& level = *level_ptr;
  level.down.out = level.mesh.num_vertices();
  level.down.in = fine.num_vertices();
  for (int64_t j = 0; j < level.down.out; ++j) {
    level.down.rows.push_back(j);
    level.down.cols.push_back(level.kept[j]);
    level.down.values.push_back(1.0f);
  }
  std::vector<int32_t> exact(fine.num_vertices(), -1);
  for (size_t j = 0; j < level.kept.size(); ++j) {
    exact[level.kept[j]] = static_cast<int32_t>(j);
  }
  level.up = ClosestPointUpsampler(fine, level.mesh, exact);
}

}  // namespace

bool HierarchiesEqual(const MeshHierarchy& a, const MeshHierarchy& b) {
  if (a.factor != b.factor || !MeshesEqual(a.input, b.input) ||
      a.levels.size() != b.levels.size()) {
    return false;
  }
  for (size_t l = 0; l < a.levels.size(); ++l) {
    const HierarchyLevel& x = a.levels[l];
    const HierarchyLevel& y = b.levels[l];
    if (!MeshesEqual(x.mesh, y.mesh) || x.kept != y.kept ||
        x.face_origin != y.face_origin || !SparseOpsEqual(x.down, y.down) ||
        !SparseOpsEqual(x.up, y.up)) {
      return false;
    }
  }
  return true;
}

SparseOp ClosestPointUpsampler(const Mesh& fine, const Mesh& coarse,
                               const std::vector<int32_t>& exact) {
  SparseOp up;
  up.out = fine.num_vertices();
  up.in = coarse.num_vertices();
  up.rows.reserve(3 * up.out);
  up.cols.reserve(3 * up.out);
  up.values.reserve(3 * up.out);
  const TriangleTree tree(coarse);
  for (int64_t i = 0; i < fine.num_vertices(); ++i) {
    if (static_cast<size_t>(i) < exact.size() && exact[i] >= 0) {
      up.rows.push_back(i);
      up.cols.push_back(exact[i]);
      up.values.push_back(1.0f);
      continue;
    }
    const SurfacePoint sp =
        tree.Closest(fine.positions.row(i).transpose().cast<double>());
    std::pair<int64_t, double> entries[3];
    int n = 0;
    double sum = 0;
    for (int k = 0; k < 3; ++k) {
      if (sp.barycentric[k] > 0) {
        entries[n++] = {coarse.triangles(sp.face, k), sp.barycentric[k]};
        sum += sp.barycentric[k];
      }
    }
    std::sort(entries, entries + n);
    for (int k = 0; k < n; ++k) {
      up.rows.push_back(i);
      up.cols.push_back(entries[k].first);
      up.values.push_back(static_cast<float>(entries[k].second / sum));
    }
  }
  return up;
}

absl::StatusOr<HierarchyLevel> DecimateLevel(const Mesh& fine, int64_t target,
                                             const HierarchyOptions& options) {
  if (!(options.max_normal_deviation_degrees > 0 &&
        options.max_normal_deviation_degrees <= 180)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_normal_deviation_degrees (", options.max_normal_deviation_degrees,
        ") must be in (0, 180]"));
  }
  ASSIGN_OR_RETURN(HalfedgeMesh om, topology_internal::BuildHalfedgeMesh(fine));
  HierarchyLevel level;
  try {
    int64_t unreferenced = 0;
    for (auto v : om.vertices()) unreferenced += om.is_isolated(v) ? 1 : 0;
    // Our own requests (reference counted) keep the status flags alive after
    // the decimater releases its requests.
    om.request_vertex_status();
    om.request_edge_status();
    om.request_face_status();
    {
      Decimater decimater(om);
      QuadricModule::Handle quadric;
      NormalModule::Handle normal;
      decimater.add(quadric);
      decimater.add(normal);
      decimater.module(normal).set_max_deviation_degrees(
          options.max_normal_deviation_degrees);
      if (!decimater.initialize()) {
        return absl::InternalError("OpenMesh decimater failed to initialize");
      }
      decimater.decimate_to(static_cast<size_t>(target + unreferenced));
    }
    // Survivors: not removed and still on a face, ascending.
    std::vector<int32_t> coarse_of(om.n_vertices(), -1);
    for (size_t v = 0; v < om.n_vertices(); ++v) {
      const OpenMesh::VertexHandle vh(static_cast<int>(v));
      if (om.status(vh).deleted() || om.is_isolated(vh)) continue;
      coarse_of[v] = static_cast<int32_t>(level.kept.size());
      level.kept.push_back(static_cast<int32_t>(v));
    }
    const int64_t n_coarse = static_cast<int64_t>(level.kept.size());
    if (n_coarse > target) {
      return absl::FailedPreconditionError(absl::StrCat(
          "decimation stopped at ", n_coarse, " vertices, target ", target,
          ": no legal collapse left (manifold, boundary and normal checks)"));
    }
    std::vector<int32_t> faces;
    for (size_t f = 0; f < om.n_faces(); ++f) {
      const OpenMesh::FaceHandle fh(static_cast<int>(f));
      if (om.status(fh).deleted()) continue;
      for (auto v : om.fv_range(fh)) faces.push_back(coarse_of[v.idx()]);
      level.face_origin.push_back(static_cast<int32_t>(f));
    }
    level.mesh.positions.resize(n_coarse, 3);
    for (int64_t j = 0; j < n_coarse; ++j) {
      level.mesh.positions.row(j) = fine.positions.row(level.kept[j]);
    }
    level.mesh.triangles = Eigen::Map<const Triangles>(
        faces.data(), static_cast<int64_t>(faces.size() / 3), 3);
    if (level.mesh.num_faces() == 0) {
      return absl::FailedPreconditionError(
          "decimation left no faces; the target is too small");
    }
    FillOperators(fine, &level);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("decimation failed: ", e.what()));
  }
  return level;
}

absl::StatusOr<MeshHierarchy> BuildHierarchy(const Mesh& mesh,
                                             const HierarchyOptions& options) {
  if (options.levels < 0 || options.factor < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("hierarchy levels (", options.levels,
                     ") must be >= 0 and factor (", options.factor, ") >= 1"));
  }
  MeshHierarchy h;
  h.factor = options.factor;
  try {
    h.input = mesh;
  } catch (const std::exception& e) {
    return absl::ResourceExhaustedError(e.what());
  }
  for (int l = 0; l < options.levels; ++l) {
    const Mesh& fine = h.MeshAt(l);
    const int64_t target =
        (fine.num_vertices() + options.factor - 1) / options.factor;
    absl::StatusOr<HierarchyLevel> level = DecimateLevel(fine, target, options);
    if (!level.ok()) {
      return absl::Status(
          level.status().code(),
          absl::StrCat("hierarchy level ", l + 1, " (", fine.num_vertices(),
                       " -> ", target,
                       " vertices): ", level.status().message()));
    }
    h.levels.push_back(*std::move(level));
  }
  return h;
}

}  // namespace facetune
