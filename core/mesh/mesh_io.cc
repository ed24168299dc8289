#include "core/mesh/mesh_io.h"

#include <cstdio>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/mesh/obj_reader.h"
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
  } else if (format == MeshFormat::kObj) {
    ASSIGN_OR_RETURN(const std::string text,
                     ReadFileToString(path, options.max_file_bytes));
    ASSIGN_OR_RETURN(mesh, ParseObj(text, path));
  } else {
    ASSIGN_OR_RETURN(const int64_t declared,
                     PrecheckMeshFile(path, format, size));
    ASSIGN_OR_RETURN(mesh, ReadWithOpenMesh(path));
    if (declared >= 0 && mesh.num_vertices() != declared) {
      return absl::InvalidArgumentError(absl::StrCat(
          "cannot parse ", path, ": it ", "declares ", declared,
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

namespace {

// OBJ ("v x y z" / "f a b c", 1-based) or ASCII OFF, %.<precision>g.
std::string TextMesh(MeshFormat format, const Mesh& mesh, int precision) {
  std::string out;
  out.reserve(
      static_cast<size_t>(mesh.num_vertices() * 40 + mesh.num_faces() * 24));
  const int base = format == MeshFormat::kObj ? 1 : 0;
  if (format == MeshFormat::kObj) {
    absl::StrAppend(&out, "# ", mesh.num_vertices(), " vertices, ",
                    mesh.num_faces(), " faces\n");
  } else {
    absl::StrAppend(&out, "OFF\n", mesh.num_vertices(), " ", mesh.num_faces(),
                    " 0\n");
  }
  char buf[128];
  const char* vfmt =
      format == MeshFormat::kObj ? "v %.*g %.*g %.*g\n" : "%.*g %.*g %.*g\n";
  for (int64_t v = 0; v < mesh.num_vertices(); ++v) {
    const int n = std::snprintf(
        buf, sizeof(buf), vfmt, precision, mesh.positions(v, 0), precision,
        mesh.positions(v, 1), precision, mesh.positions(v, 2));
    out.append(buf, static_cast<size_t>(n));
  }
  const char* ffmt =
      format == MeshFormat::kObj ? "f %d %d %d\n" : "3 %d %d %d\n";
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    const int n =
        std::snprintf(buf, sizeof(buf), ffmt, mesh.triangles(f, 0) + base,
                      mesh.triangles(f, 1) + base, mesh.triangles(f, 2) + base);
    out.append(buf, static_cast<size_t>(n));
  }
  return out;
}

}  // namespace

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
  if (format == MeshFormat::kObj || format == MeshFormat::kOff) {
    // OpenMesh's text writers format with std::fixed, which drops the
    // significant digits of coordinates near zero (1e-6 -> 0.000001000);
    // these formats are simple enough to write exactly ourselves.
    return WriteFileAtomically(path, TextMesh(format, mesh, options.precision));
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
