// An OBJ file with new vertex positions and nothing else changed: how a
// result on a user's own head keeps its UVs, normals' indices, groups,
// materials and comments (docs/registration.md, "Results on the user's
// mesh").
#ifndef FACETUNE_CORE_MESH_OBJ_REWRITE_H_
#define FACETUNE_CORE_MESH_OBJ_REWRITE_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"

namespace facetune {

// `obj` (an OBJ file's text) with its vertex records' positions replaced by
// `positions` ([V, 3] float32, in the file's units; V the number of "v"
// records, in file order, which is the order ReadMesh gives): the first
// three numbers of each "v x y z ..." line rewritten in their shortest
// round-trip form, anything after them (vertex colours) kept; every other
// byte (vt, vn, f with its texture and normal indices, g, o, s, mtllib,
// usemtl, comments, line endings) unchanged. Vertex normals ("vn") are kept
// as they were: a caller that moved the surface recomputes them.
// InvalidArgument naming the counts when V differs, and for a vertex record
// without three coordinates (naming its line).
absl::StatusOr<std::string> ReplaceObjPositions(absl::string_view obj,
                                                const Positions& positions);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_OBJ_REWRITE_H_
