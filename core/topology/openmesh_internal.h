// Internal to core/topology (included by .cc files only, never by a public
// header): the OpenMesh halfedge mesh built from a facetune::Mesh.
#ifndef FACETUNE_CORE_TOPOLOGY_OPENMESH_INTERNAL_H_
#define FACETUNE_CORE_TOPOLOGY_OPENMESH_INTERNAL_H_

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune::topology_internal {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using HalfedgeMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

// Adds every vertex (OpenMesh vertex i is mesh vertex i) and then every face
// in order, as openmesh-python's TriMesh(points, faces) does, so circulators
// start where they start there. InvalidArgument if the mesh fails
// ValidateMesh or a face cannot be added (non-manifold edge or vertex, or a
// duplicated face); the message names the face. Catches OpenMesh exceptions.
absl::StatusOr<HalfedgeMesh> BuildHalfedgeMesh(const Mesh& mesh);

}  // namespace facetune::topology_internal

#endif  // FACETUNE_CORE_TOPOLOGY_OPENMESH_INTERNAL_H_
