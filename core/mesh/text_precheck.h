// Internal to core/mesh: cheap checks of a mesh file's header against its
// size, run before OpenMesh's readers. OpenMesh trusts declared counts (a PLY
// or OFF header that declares 2^31 vertices makes it loop on a failed stream
// or allocate), so counts that cannot fit in the file are rejected first.
#ifndef FACETUNE_CORE_MESH_TEXT_PRECHECK_H_
#define FACETUNE_CORE_MESH_TEXT_PRECHECK_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "core/mesh/mesh_io.h"

namespace facetune {

absl::Status PrecheckMeshFile(const std::string& path, MeshFormat format,
                              int64_t file_bytes);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_TEXT_PRECHECK_H_
