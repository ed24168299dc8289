#include "core/topology/spiral.h"

#include <algorithm>
#include <exception>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/topology/hierarchy.h"
#include "core/topology/openmesh_internal.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

using topology_internal::HalfedgeMesh;

// Neighbours of every vertex in circulator order, as CSR.
struct Rings {
  std::vector<int32_t> offsets;  // [V + 1]
  std::vector<int32_t> ids;      // [offsets[V]]
};

Rings CirculatorRings(const HalfedgeMesh& om) {
  Rings rings;
  rings.offsets.reserve(om.n_vertices() + 1);
  rings.offsets.push_back(0);
  for (size_t v = 0; v < om.n_vertices(); ++v) {
    for (auto vv : om.vv_range(OpenMesh::VertexHandle(static_cast<int>(v)))) {
      rings.ids.push_back(vv.idx());
    }
    rings.offsets.push_back(static_cast<int32_t>(rings.ids.size()));
  }
  return rings;
}

// Builds one vertex's sequence; scratch arrays are shared across vertices
// and cleared by stamps.
class SpiralBuilder {
 public:
  SpiralBuilder(const Rings& rings, const Positions& positions)
      : rings_(rings),
        positions_(positions),
        used_(positions.rows(), -1),
        in_last_(positions.rows(), -1) {}

  // Up to `want` entries: v, its rings, then (if v's component ran out)
  // nearest other vertices.
  std::vector<int32_t> Build(int32_t v0, int want) {
    ++stamp_;
    std::vector<int32_t> spiral = {v0};
    Use(v0);
    std::vector<int32_t> last_ring(Begin(v0), End(v0));
    std::vector<int32_t> next_ring = NextRing(last_ring);
    Append(last_ring, &spiral);
    while (static_cast<int>(spiral.size() + next_ring.size()) < want) {
      if (next_ring.empty()) break;
      last_ring = std::move(next_ring);
      next_ring = NextRing(last_ring);
      Append(last_ring, &spiral);
    }
    Append(next_ring, &spiral);
    if (static_cast<int>(spiral.size()) < want) FillNearest(want, &spiral);
    if (static_cast<int>(spiral.size()) > want) spiral.resize(want);
    return spiral;
  }

 private:
  const int32_t* Begin(int32_t v) const {
    return rings_.ids.data() + rings_.offsets[v];
  }
  const int32_t* End(int32_t v) const {
    return rings_.ids.data() + rings_.offsets[v + 1];
  }
  bool Used(int32_t v) const { return used_[v] == stamp_; }
  void Use(int32_t v) { used_[v] = stamp_; }

  // Marks `ring` used (it joins the sequence) and appends it.
  void Append(const std::vector<int32_t>& ring, std::vector<int32_t>* out) {
    for (int32_t v : ring) Use(v);
    out->insert(out->end(), ring.begin(), ring.end());
  }

  // generate_spiral_seq.py's _next_ring: "new" means not in the sequence,
  // not in the last ring and not yet in the result.
  std::vector<int32_t> NextRing(const std::vector<int32_t>& last_ring) {
    ++ring_stamp_;
    for (int32_t v : last_ring) in_last_[v] = ring_stamp_;
    std::vector<int32_t> res;
    ++res_stamp_;
    auto is_new = [&](int32_t v) {
      return !Used(v) && in_last_[v] != ring_stamp_ && !InRes(v);
    };
    for (int32_t v1 : last_ring) {
      bool after_last_ring = false;
      for (const int32_t* p = Begin(v1); p != End(v1); ++p) {
        if (after_last_ring && is_new(*p)) AddRes(*p, &res);
        if (in_last_[*p] == ring_stamp_) after_last_ring = true;
      }
      for (const int32_t* p = Begin(v1); p != End(v1); ++p) {
        if (in_last_[*p] == ring_stamp_) break;
        if (is_new(*p)) AddRes(*p, &res);
      }
    }
    return res;
  }
  bool InRes(int32_t v) const {
    return res_mark_.size() > static_cast<size_t>(v) &&
           res_mark_[v] == res_stamp_;
  }
  void AddRes(int32_t v, std::vector<int32_t>* res) {
    if (res_mark_.size() != used_.size()) res_mark_.assign(used_.size(), -1);
    res_mark_[v] = res_stamp_;
    res->push_back(v);
  }

  void FillNearest(int want, std::vector<int32_t>* spiral) {
    const int32_t v0 = (*spiral)[0];
    const Eigen::RowVector3d p0 = positions_.row(v0).cast<double>();
    std::vector<std::pair<double, int32_t>> candidates;
    for (int32_t v = 0; v < static_cast<int32_t>(positions_.rows()); ++v) {
      if (Used(v)) continue;
      candidates.emplace_back(
          (positions_.row(v).cast<double>() - p0).squaredNorm(), v);
    }
    const size_t need =
        std::min(candidates.size(), static_cast<size_t>(want) - spiral->size());
    std::partial_sort(candidates.begin(), candidates.begin() + need,
                      candidates.end());
    for (size_t k = 0; k < need; ++k) spiral->push_back(candidates[k].second);
  }

  const Rings& rings_;
  const Positions& positions_;
  std::vector<int> used_;
  std::vector<int> in_last_;
  std::vector<int> res_mark_;
  int stamp_ = 0;
  int ring_stamp_ = 0;
  int res_stamp_ = 0;
};

}  // namespace

bool SpiralsEqual(const Spirals& a, const Spirals& b) {
  return a.length == b.length && a.dilation == b.dilation &&
         a.indices.rows() == b.indices.rows() &&
         a.indices.cols() == b.indices.cols() && a.indices == b.indices;
}

absl::StatusOr<Spirals> ComputeSpirals(const Mesh& mesh,
                                       const SpiralOptions& options) {
  if (options.length < 1 || options.dilation < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("spiral length (", options.length, ") and dilation (",
                     options.dilation, ") must be at least 1"));
  }
  const int64_t want64 =
      static_cast<int64_t>(options.length) * options.dilation;
  if (want64 > mesh.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat("spiral length * dilation (", want64,
                     ") exceeds the vertex count (", mesh.num_vertices(), ")"));
  }
  ASSIGN_OR_RETURN(HalfedgeMesh om, topology_internal::BuildHalfedgeMesh(mesh));
  const int want = static_cast<int>(want64);
  try {
    const Rings rings = CirculatorRings(om);
    SpiralBuilder builder(rings, mesh.positions);
    Spirals out;
    out.length = options.length;
    out.dilation = options.dilation;
    out.indices.resize(mesh.num_vertices(), options.length);
    for (int32_t v = 0; v < static_cast<int32_t>(mesh.num_vertices()); ++v) {
      const std::vector<int32_t> seq = builder.Build(v, want);
      for (int k = 0; k < options.length; ++k) {
        out.indices(v, k) = seq[static_cast<size_t>(k) * options.dilation];
      }
    }
    return out;
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("spiral computation failed: ", e.what()));
  }
}

absl::StatusOr<std::vector<Spirals>> ComputeHierarchySpirals(
    const MeshHierarchy& hierarchy, const SpiralOptions& options) {
  std::vector<Spirals> out;
  for (size_t l = 0; l <= hierarchy.levels.size(); ++l) {
    absl::StatusOr<Spirals> s = ComputeSpirals(hierarchy.MeshAt(l), options);
    if (!s.ok()) {
      return absl::Status(
          s.status().code(),
          absl::StrCat("spirals of level ", l, ": ", s.status().message()));
    }
    out.push_back(*std::move(s));
  }
  return out;
}

}  // namespace facetune
