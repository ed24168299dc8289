#include "core/topology/decimate.h"

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModEdgeLengthT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <exception>

#include "absl/strings/str_cat.h"
#include "core/topology/openmesh_internal.h"
#include "core/util/status_macros.h"

namespace facetune {

using topology_internal::HalfedgeMesh;

absl::StatusOr<Decimated> Decimate(const Mesh& mesh, int64_t target_vertices) {
  if (target_vertices < 3 || target_vertices > mesh.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Decimate: target ", target_vertices, " vertices for a ",
                     mesh.num_vertices(), "-vertex mesh"));
  }
  ASSIGN_OR_RETURN(HalfedgeMesh hm, topology_internal::BuildHalfedgeMesh(mesh));
  try {
    OpenMesh::VPropHandleT<int32_t> origin;
    hm.add_property(origin);
    for (const auto v : hm.vertices()) hm.property(origin, v) = v.idx();
    hm.request_vertex_status();
    hm.request_edge_status();
    hm.request_face_status();
    hm.request_face_normals();
    hm.update_face_normals();
    OpenMesh::Decimater::DecimaterT<HalfedgeMesh> decimater(hm);
    OpenMesh::Decimater::ModEdgeLengthT<HalfedgeMesh>::Handle length;
    OpenMesh::Decimater::ModNormalFlippingT<HalfedgeMesh>::Handle flipping;
    OpenMesh::Decimater::ModAspectRatioT<HalfedgeMesh>::Handle aspect;
    decimater.add(length);
    decimater.add(flipping);
    decimater.add(aspect);
    // The priority: every edge, shortest first.
    decimater.module(length).set_binary(false);
    decimater.module(aspect).set_binary(true);
    if (!decimater.initialize()) {
      return absl::InternalError(
          "Decimate: OpenMesh's decimater did not start");
    }
    decimater.decimate_to(static_cast<size_t>(target_vertices));
    hm.garbage_collection();
    Decimated out;
    out.mesh.positions.resize(static_cast<int64_t>(hm.n_vertices()), 3);
    out.kept.resize(hm.n_vertices());
    for (const auto v : hm.vertices()) {
      out.kept[v.idx()] = hm.property(origin, v);
      out.mesh.positions.row(v.idx()) =
          mesh.positions.row(hm.property(origin, v));
    }
    out.mesh.triangles.resize(static_cast<int64_t>(hm.n_faces()), 3);
    for (const auto f : hm.faces()) {
      int k = 0;
      for (const auto v : hm.fv_range(f)) {
        out.mesh.triangles(f.idx(), k++) = v.idx();
      }
    }
    return out;
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("OpenMesh failed decimating: ", e.what()));
  }
}

}  // namespace facetune
