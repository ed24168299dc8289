#include "server/user_mesh_wire.h"

#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/mesh/uv_seams.h"
#include "core/util/status_macros.h"
#include "server/register_wire.h"

namespace facetune::server {

absl::StatusOr<std::vector<UserFace>> ParseUserMeshes(
    const LoadedModel& m,
    const google::protobuf::RepeatedPtrField<v1::UserMesh>& in,
    absl::string_view field, const IctModel* prior, CallContext& call) {
  RETURN_IF_ERROR(CheckUserMeshCount(in.size(), field));
  std::vector<UserFace> out;
  out.reserve(in.size());
  for (int i = 0; i < in.size(); ++i) {
    const v1::UserMesh& u = in[i];
    const std::string at = absl::StrCat(field, "[", i, "]");
    UserFace face;
    ASSIGN_OR_RETURN(face.head, DecodeHead(u.head(), at + ".head", call));
    if (u.corner_uvs().size() % 2 != 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(at, ": corner UVs: an odd count of ",
                       u.corner_uvs().size(), " floats"));
    }
    face.corner_uvs = Eigen::Map<const CornerUvs>(u.corner_uvs().data(),
                                                  u.corner_uvs().size() / 2, 2);
    if (absl::Status s = CheckCornerUvs(face.head.num_faces(), face.corner_uvs);
        !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(at, ": ", s.message()));
    }
    face.carry.separate_parts =
        u.separate_parts() == v1::UserMesh::SEPARATE_PARTS_RIGID
            ? SeparateParts::kRigid
            : SeparateParts::kStill;
    if (u.has_registration()) {
      ASSIGN_OR_RETURN(
          face.registration,
          ParseRegistration(m, u.registration(), face.head.num_vertices(),
                            at + ".registration", call));
    } else {
      if (absl::Status no = CheckRegistrationPrior(m, prior); !no.ok()) {
        return absl::Status(
            no.code(),
            absl::StrCat(at, ": a mesh of ", face.head.num_vertices(),
                         " vertices and ", face.head.num_faces(),
                         " triangles is not one of the template (",
                         m.model->template_mesh().num_vertices(),
                         " vertices) and needs registering, but ",
                         no.message()));
      }
      RegistrationOptions options;
      RETURN_IF_ERROR(
          ParseLandmarks(u.landmarks(), at + ".landmarks", &options));
      MemoryBudget::Reservation working;
      if (call.budget != nullptr) {
        ASSIGN_OR_RETURN(
            working,
            call.budget->Reserve(RegisterWorkingBytes(face.head.num_vertices()),
                                 "the registration"));
      }
      absl::StatusOr<Registration> r = TimedModelCall(
          call, [&] { return RegisterFace(*prior, face.head, options); });
      if (!r.ok()) {
        return absl::Status(r.status().code(),
                            absl::StrCat(at, ": ", r.status().message()));
      }
      face.registration = *std::move(r);
    }
    out.push_back(std::move(face));
  }
  return out;
}

absl::StatusOr<std::vector<Positions>> CarryToUser(
    const LoadedModel& m, const UserFace& user,
    const std::vector<Positions>& faces) {
  std::vector<Positions> out;
  out.reserve(faces.size());
  for (const Positions& after : faces) {
    ASSIGN_OR_RETURN(
        CarriedMesh carried,
        CarryToUserMesh(user.head, user.registration,
                        m.model->template_mesh().triangles,
                        user.registration.face, after, user.carry));
    out.push_back(std::move(carried.positions));
  }
  return out;
}

absl::Status AppendUserMeshes(const LoadedModel& m,
                              const std::vector<UserFace>& users,
                              const std::vector<Positions>& results,
                              const DracoEncodeOptions& e,
                              google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                              CallContext& call) {
  if (results.size() != users.size()) {
    return absl::InternalError(absl::StrCat(results.size(), " results for ",
                                            users.size(), " user meshes"));
  }
  for (size_t i = 0; i < users.size(); ++i) {
    ASSIGN_OR_RETURN(const std::vector<Positions> carried,
                     CarryToUser(m, users[i], {results[i]}));
    RETURN_IF_ERROR(
        EncodeMeshes(users[i].head.triangles, carried, e, out, call));
  }
  return absl::OkStatus();
}

}  // namespace facetune::server
