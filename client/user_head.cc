#include "client/user_head.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/obj_rewrite.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::client {

absl::StatusOr<InputFace> ReadInputFace(FaceTuneClient& client,
                                        const std::string& path,
                                        const v1::ModelRef& model) {
  InputFace in;
  const auto format = MeshFormatFromPath(path);
  if (!format.ok() || *format != MeshFormat::kStl) {
    ReadMeshOptions read;
    read.validate.reject_degenerate_faces = false;
    read.validate.require_faces = false;
    ASSIGN_OR_RETURN(Mesh mesh, ReadMesh(path, read));
    ASSIGN_OR_RETURN(const std::shared_ptr<const ModelTemplate> t,
                     client.Template(model));
    const bool on_template = mesh.num_faces() == 0 ||
                             (mesh.num_vertices() == t->mesh.num_vertices() &&
                              SameTriangles(mesh.triangles, t->mesh.triangles));
    if (!on_template) {
      in.head = std::move(mesh);
      if (format.ok() && *format == MeshFormat::kObj) {
        ASSIGN_OR_RETURN(in.head_obj, ReadFileToString(path));
      }
      return in;
    }
  }
  ASSIGN_OR_RETURN(in.template_draco,
                   client.ReadWireMesh(path, model, &in.triangles));
  return in;
}

absl::StatusOr<v1::UserMesh> UserMeshOf(const Mesh& head,
                                        const CornerUvs& corner_uvs) {
  DracoEncodeOptions e;
  e.method = DracoMethod::kSequential;  // keeps the file's vertex order
  e.position_bits = 0;
  v1::UserMesh u;
  ASSIGN_OR_RETURN(*u.mutable_head()->mutable_draco(), EncodeDraco(head, e));
  u.mutable_corner_uvs()->Add(corner_uvs.data(),
                              corner_uvs.data() + corner_uvs.size());
  return u;
}

absl::Status WriteUserMesh(const v1::Mesh& wire, const InputFace& input,
                           const std::string& path) {
  const Mesh& head = *input.head;
  DracoDecodeOptions decode;
  decode.expected_vertices = head.num_vertices();
  decode.validate.require_faces = false;
  decode.validate.reject_degenerate_faces = false;
  absl::StatusOr<Mesh> m = DecodeDraco(wire.draco(), decode);
  if (!m.ok()) {
    return absl::Status(m.status().code(),
                        absl::StrCat("response user mesh for ", path, ": ",
                                     m.status().message()));
  }
  const auto format = MeshFormatFromPath(path);
  if (!input.head_obj.empty() && format.ok() && *format == MeshFormat::kObj) {
    ASSIGN_OR_RETURN(const std::string obj,
                     ReplaceObjPositions(input.head_obj, m->positions));
    return WriteFileAtomically(path, obj);
  }
  return WriteMesh(path, Mesh{std::move(m->positions), head.triangles});
}

}  // namespace facetune::client
