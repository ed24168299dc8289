// Internal to core/mesh: cheap checks of a mesh file's header against its
// size, run before OpenMesh's readers. OpenMesh trusts declared counts (a PLY
// or OFF header that declares 2^31 vertices makes it loop on a failed stream
// or allocate), so counts that cannot fit in the file are rejected first.
#ifndef FACETUNE_CORE_MESH_TEXT_PRECHECK_H_
#define FACETUNE_CORE_MESH_TEXT_PRECHECK_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/mesh_io.h"

namespace facetune {

// Returns the number of vertices the file declares (PLY, OFF), or -1 where
// the format has no such count (STL; OBJ is parsed by obj_reader.h). The
// reader's result must have exactly that many: OpenMesh skips a vertex it
// cannot parse, which would shift every later index.
absl::StatusOr<int64_t> PrecheckMeshFile(const std::string& path,
                                         MeshFormat format, int64_t file_bytes);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_TEXT_PRECHECK_H_
