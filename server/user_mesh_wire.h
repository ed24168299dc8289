// facetune.v1.UserMesh (a head of any topology in Transfer, Neutralize and
// GenerateRig) <-> core: the head, its registration (sent back by the
// client, or computed in the call) and the rule for separate parts; and the
// model's template results carried to the head (core/data/user_mesh.h),
// which EncodeMeshes(head.triangles, ...) answers in the head's order.
#ifndef FACETUNE_SERVER_USER_MESH_WIRE_H_
#define FACETUNE_SERVER_USER_MESH_WIRE_H_

#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/data/face_registration.h"
#include "core/data/user_mesh.h"
#include "core/mesh/uv_seams.h"
#include "facetune/v1/facetune.pb.h"
#include "server/wire.h"

namespace facetune::server {

struct UserFace {
  Mesh head;                  // the user's mesh, decoded vertex order
  Registration registration;  // its face is what the model runs on
  CarryOptions carry;
  CornerUvs corner_uvs;  // [3F, 2] per corner of head.triangles, or empty
};

// Each UserMesh decoded, with its registration: parsed (ParseRegistration)
// when the request carries one, else registered here with `prior` (null:
// FAILED_PRECONDITION, see CheckRegistrationPrior), holding the
// registration's working memory in call.budget while it runs.
absl::StatusOr<std::vector<UserFace>> ParseUserMeshes(
    const LoadedModel& m,
    const google::protobuf::RepeatedPtrField<v1::UserMesh>& in,
    absl::string_view field, const IctModel* prior, CallContext& call);

// `faces` (the model's results on `user`'s registered face, template
// topology) as `user`'s mesh, one per face: positions in the user's frame.
absl::StatusOr<std::vector<Positions>> CarryToUser(
    const LoadedModel& m, const UserFace& user,
    const std::vector<Positions>& faces);

// Carries results[i] (the model's output for users[i]'s registered face)
// to users[i]'s head and appends it to `out` encoded with `e`, in the
// head's vertex order (with its triangles unless `e` is positions only).
absl::Status AppendUserMeshes(const LoadedModel& m,
                              const std::vector<UserFace>& users,
                              const std::vector<Positions>& results,
                              const DracoEncodeOptions& e,
                              google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                              CallContext& call);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_USER_MESH_WIRE_H_
