#include "core/topology/openmesh_internal.h"

#include <exception>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/validate.h"
#include "core/util/status_macros.h"

namespace facetune::topology_internal {

absl::StatusOr<HalfedgeMesh> BuildHalfedgeMesh(const Mesh& mesh) {
  RETURN_IF_ERROR(ValidateMesh(mesh));
  try {
    HalfedgeMesh om;
    om.reserve(mesh.num_vertices(), 3 * mesh.num_faces(), mesh.num_faces());
    for (int64_t i = 0; i < mesh.num_vertices(); ++i) {
      om.add_vertex(HalfedgeMesh::Point(
          mesh.positions(i, 0), mesh.positions(i, 1), mesh.positions(i, 2)));
    }
    for (int64_t f = 0; f < mesh.num_faces(); ++f) {
      const int a = mesh.triangles(f, 0);
      const int b = mesh.triangles(f, 1);
      const int c = mesh.triangles(f, 2);
      const OpenMesh::FaceHandle fh =
          om.add_face(OpenMesh::VertexHandle(a), OpenMesh::VertexHandle(b),
                      OpenMesh::VertexHandle(c));
      if (!fh.is_valid()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "face ", f, " (", a, ", ", b, ", ", c,
            ") makes the mesh non-manifold (an edge used by more than two "
            "faces, a vertex joining separate fans, inconsistent orientation "
            "or a repeated face)"));
      }
    }
    return om;
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("OpenMesh failed building the mesh: ", e.what()));
  }
}

}  // namespace facetune::topology_internal
