// Heads of any topology in the CLI: `facetune transfer`, `neutralize` and
// `rig` take a mesh of the model's template as before, and any other mesh
// (another vertex count or order, other triangles, a whole head in metres)
// as a UserMesh that the server registers in the call and answers in the
// mesh's own topology (docs/registration.md).
#ifndef FACETUNE_CLIENT_USER_HEAD_H_
#define FACETUNE_CLIENT_USER_HEAD_H_

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "client/rpc_client.h"
#include "core/mesh/mesh.h"
#include "core/mesh/uv_seams.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {

// An input face file: a mesh of the model's template (its wire bytes and
// the file's triangles, as ReadWireMesh gives), or a head of another
// topology.
struct InputFace {
  std::string template_draco;  // set for a template mesh
  Triangles triangles;         // the file's triangles, template meshes
  std::optional<Mesh> head;    // set for any other mesh
  // The head's file when it is an OBJ: answers written as OBJ are this file
  // with new positions (ReplaceObjPositions: UVs, normals' indices, groups
  // and materials kept).
  std::string head_obj;
};

// A file with the template's vertex count and triangles (in any order and
// rotation), or without triangles, or an STL, is a template mesh; any other
// mesh with triangles is a head.
absl::StatusOr<InputFace> ReadInputFace(FaceTuneClient& client,
                                        const std::string& path,
                                        const v1::ModelRef& model);

// The head as a UserMesh to register in the call (lossless, its order),
// with `corner_uvs` ([3F, 2] or empty) as UserMesh.corner_uvs.
absl::StatusOr<v1::UserMesh> UserMeshOf(const Mesh& head,
                                        const CornerUvs& corner_uvs = {});

// A user mesh of an answer written to `path`: for an OBJ head and an .obj
// path, the head's own file with the answer's positions; else a mesh of the
// answer's positions and the head's triangles. Atomic.
absl::Status WriteUserMesh(const v1::Mesh& wire, const InputFace& input,
                           const std::string& path);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_USER_HEAD_H_
