// Internal to core/mesh: facetune's own Wavefront OBJ parser.
//
// Reads "v x y z" and "f ..." records, and "vt" on request (face tokens
// i, i/t, i//n, i/t/n; negative indices count back from the last vertex);
// ignores every other record (vn, g, o, s, usemtl, mtllib, l, p, comments).
// Polygons are fan-triangulated. Five times faster than OpenMesh's OBJ reader,
// which matters when a dataset is 6,600 files, and precise about errors:
// OpenMesh silently skips a vertex line it cannot parse; this names the line.
#ifndef FACETUNE_CORE_MESH_OBJ_READER_H_
#define FACETUNE_CORE_MESH_OBJ_READER_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"
#include "core/mesh/uv_seams.h"

namespace facetune {

// `name` is used in error messages ("name:LINE: ..."). The result is not
// validated (indices may be out of range, coordinates non-finite). With
// `corner_uvs`, "vt u v" records are read too and each triangle corner's
// UV returned there ([3F, 2], in the triangles' order; empty when no face
// token names a texture index; InvalidArgument when only some do, or for a
// texture index outside the vt records).
absl::StatusOr<Mesh> ParseObj(absl::string_view text, const std::string& name,
                              CornerUvs* corner_uvs = nullptr);

// The next whitespace-separated token (spaces, tabs, '\r') of [*p, end),
// *p moved past it; empty at the end of the line. Shared with
// obj_rewrite.cc.
absl::string_view ObjToken(const char** p, const char* end);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_OBJ_READER_H_
