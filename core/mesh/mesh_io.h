// Reading and writing mesh files, format chosen by extension:
//   .ply (ASCII or binary), .off, .stl (ASCII or binary) through OpenMesh's
//   readers (and writers for PLY and STL), .obj through facetune's own parser
//   (obj_reader.h), and .drc through the Draco codec.
//
// Vertex order is preserved exactly and unreferenced vertices are kept, for
// every format but STL, which stores a triangle soup: its reader merges equal
// points in order of first appearance and cannot hold unreferenced vertices.
// Polygons are fan-triangulated, (a,b,c,d) -> (a,b,c), (a,c,d).
// Floats are written with 9 significant digits (%.9g), so text formats
// round-trip float32 exactly. OBJ and OFF are written by facetune itself
// (OpenMesh's text writers use fixed-point notation, which loses digits near
// zero); PLY and STL by OpenMesh.
//
// Errors: NotFound (missing file), InvalidArgument (unsupported extension,
// parse error, invalid mesh: the message says which), PermissionDenied /
// Unavailable (filesystem). Files are written atomically (temporary + rename).
// Thread-safety: reentrant. OpenMesh's readers and writers are process-wide
// singletons with per-file state, so PLY, OFF and STL reads and PLY and STL
// writes are serialized by one internal mutex; OBJ and .drc run in parallel.
// OpenMesh logs parse problems to stderr.
#ifndef FACETUNE_CORE_MESH_MESH_IO_H_
#define FACETUNE_CORE_MESH_MESH_IO_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh.h"
#include "core/mesh/validate.h"

namespace facetune {

enum class MeshFormat { kObj, kPly, kOff, kStl, kDrc };

// The format of `path` from its extension (case-insensitive).
absl::StatusOr<MeshFormat> MeshFormatFromPath(const std::string& path);
const char* MeshFormatName(MeshFormat format);

struct ReadMeshOptions {
  int64_t max_file_bytes = int64_t{1} << 31;  // bytes
  ValidateOptions validate;
  // For .drc: the decoding limits (its `validate` is replaced by the one
  // above, so one policy applies to every format).
  DracoDecodeOptions draco;
};

absl::StatusOr<Mesh> ReadMesh(const std::string& path,
                              const ReadMeshOptions& options = {});

struct WriteMeshOptions {
  // PLY and STL: binary (little endian) rather than ASCII.
  bool binary = true;
  // Significant digits for text formats; 9 round-trips float32 exactly.
  int precision = 9;
  // For .drc: a self-contained mesh (edgebreaker with vertex indices).
  DracoEncodeOptions draco;
};

absl::Status WriteMesh(const std::string& path, const Mesh& mesh,
                       const WriteMeshOptions& options = {});

// Silences OpenMesh's informational log ("[OBJWriter] : write file")
// process-wide; its error log still prints. For a binary's main(), once.
void QuietMeshIoInfoLog();

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_MESH_IO_H_
