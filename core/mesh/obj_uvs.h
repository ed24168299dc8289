// The texture coordinates of an OBJ file's triangle corners: what a rig on
// a user's own head needs to keep its UVs in a .glb (core/mesh/uv_seams.h
// splits its vertices at the seams).
#ifndef FACETUNE_CORE_MESH_OBJ_UVS_H_
#define FACETUNE_CORE_MESH_OBJ_UVS_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"
#include "core/mesh/uv_seams.h"

namespace facetune {

// `obj` (an OBJ file's text; `name` for messages): each triangle corner's
// "vt" UV, [3F, 2] in the order ReadMesh gives the file's (fan-triangulated)
// triangles; empty for a file whose faces name no texture index.
// InvalidArgument naming the line for a file ReadMesh would refuse, a bad vt
// record or texture index, and for faces of which only some have UVs.
absl::StatusOr<CornerUvs> ReadObjCornerUvs(absl::string_view obj,
                                           const std::string& name);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_OBJ_UVS_H_
