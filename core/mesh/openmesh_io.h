// Internal to core/mesh: OpenMesh readers and writers over facetune::Mesh,
// through OpenMesh's importer/exporter interfaces (no halfedge structure is
// built, so vertex order, unreferenced vertices and non-manifold faces
// survive as they are in the file).
#ifndef FACETUNE_CORE_MESH_OPENMESH_IO_H_
#define FACETUNE_CORE_MESH_OPENMESH_IO_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// Reads OBJ/PLY/OFF/STL from `path` (format from its extension). The result
// is not validated.
absl::StatusOr<Mesh> ReadWithOpenMesh(const std::string& path);

// Writes OBJ/PLY/OFF/STL to `path` directly (not atomically).
absl::Status WriteWithOpenMesh(const std::string& path, const Mesh& mesh,
                               bool binary, int precision);

// Disables OpenMesh's omlog() stream (process-wide).
void QuietOpenMeshInfoLog();

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_OPENMESH_IO_H_
