#include "core/mesh/mesh_io.h"

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/mesh/openmesh_io.h"
#include "core/mesh/text_precheck.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::StatusOr<MeshFormat> MeshFormatFromPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (ext == "obj") return MeshFormat::kObj;
  if (ext == "ply") return MeshFormat::kPly;
  if (ext == "off") return MeshFormat::kOff;
  if (ext == "stl") return MeshFormat::kStl;
  if (ext == "drc") return MeshFormat::kDrc;
  return absl::InvalidArgumentError(absl::StrCat(
      "unsupported mesh file extension \"", ext.empty() ? "" : ".", ext,
      "\" in ", path, " (supported: .obj .ply .off .stl .drc)"));
}

const char* MeshFormatName(MeshFormat format) {
  switch (format) {
    case MeshFormat::kObj:
      return "OBJ";
    case MeshFormat::kPly:
      return "PLY";
    case MeshFormat::kOff:
      return "OFF";
    case MeshFormat::kStl:
      return "STL";
    case MeshFormat::kDrc:
      return "Draco";
  }
  return "?";
}

absl::StatusOr<Mesh> ReadMesh(const std::string& path,
                              const ReadMeshOptions& options) {
  ASSIGN_OR_RETURN(const MeshFormat format, MeshFormatFromPath(path));
  ASSIGN_OR_RETURN(const int64_t size, RegularFileSize(path));
  if (size == 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, " is empty"));
  }
  if (size > options.max_file_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(path, " is ", size,
                                                   " bytes, over the limit of ",
                                                   options.max_file_bytes));
  }
  Mesh mesh;
  if (format == MeshFormat::kDrc) {
    ASSIGN_OR_RETURN(const std::string bytes,
                     ReadFileToString(path, options.max_file_bytes));
    DracoDecodeOptions draco = options.draco;
    draco.validate = options.validate;  // one validation policy per read
    absl::StatusOr<Mesh> decoded = DecodeDraco(bytes, draco);
    if (!decoded.ok()) {
      return absl::Status(decoded.status().code(),
                          absl::StrCat(path, ": ", decoded.status().message()));
    }
    mesh = *std::move(decoded);
  } else {
    ASSIGN_OR_RETURN(const int64_t declared,
                     PrecheckMeshFile(path, format, size));
    ASSIGN_OR_RETURN(mesh, ReadWithOpenMesh(path));
    if (declared >= 0 && mesh.num_vertices() != declared) {
      return absl::InvalidArgumentError(absl::StrCat(
          "cannot parse ", path, ": it ",
          format == MeshFormat::kObj ? "has " : "declares ", declared,
          " vertices but only ", mesh.num_vertices(),
          " could be read (a malformed coordinate such as \"nan\"?)"));
    }
  }
  const absl::Status valid = ValidateMesh(mesh, options.validate);
  if (!valid.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, " (", MeshFormatName(format), "): ", valid.message()));
  }
  return mesh;
}

absl::Status WriteMesh(const std::string& path, const Mesh& mesh,
                       const WriteMeshOptions& options) {
  ASSIGN_OR_RETURN(const MeshFormat format, MeshFormatFromPath(path));
  ValidateOptions validate;
  validate.reject_degenerate_faces = false;
  validate.require_faces = false;
  RETURN_IF_ERROR(ValidateMesh(mesh, validate));
  if (format == MeshFormat::kDrc) {
    ASSIGN_OR_RETURN(const std::string bytes, EncodeDraco(mesh, options.draco));
    return WriteFileAtomically(path, bytes);
  }
  const std::string tmp = TemporarySiblingPath(path);
  const absl::Status written =
      WriteWithOpenMesh(tmp, mesh, options.binary, options.precision);
  if (!written.ok()) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return written;
  }
  return CommitTemporary(tmp, path);
}

void QuietMeshIoInfoLog() { QuietOpenMeshInfoLog(); }

}  // namespace facetune
