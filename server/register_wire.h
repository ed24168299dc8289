// facetune.v1 Register messages <-> core/data/face_registration.h, as
// server/wire.h does for the template-topology calls.
#ifndef FACETUNE_SERVER_REGISTER_WIRE_H_
#define FACETUNE_SERVER_REGISTER_WIRE_H_

#include "absl/status/statusor.h"
#include "core/data/face_registration.h"
#include "facetune/v1/facetune.pb.h"
#include "server/wire.h"

namespace facetune::server {

struct ParsedRegister {
  Mesh head;  // the user's mesh, its decoded vertex order
  RegistrationOptions options;
};

// INVALID_ARGUMENT naming the field for a head that does not decode as a
// mesh with triangles, or landmarks that are not 68 x 3 floats.
absl::StatusOr<ParsedRegister> ParseRegister(const v1::RegisterRequest& request,
                                             CallContext& call);

// A user's head (RegisterRequest.head, UserMesh.head): any full Draco mesh
// with triangles, its decoded vertex order. INVALID_ARGUMENT naming `field`.
absl::StatusOr<Mesh> DecodeHead(const v1::Mesh& head, absl::string_view field,
                                CallContext& call);

// RegisterRequest.landmarks (or UserMesh.landmarks) into options.landmarks:
// none, or 68 x 3 floats (INVALID_ARGUMENT naming `field` otherwise).
absl::Status ParseLandmarks(const google::protobuf::RepeatedField<float>& in,
                            absl::string_view field,
                            RegistrationOptions* options);

// FAILED_PRECONDITION when this server cannot register for `m`: no prior
// (--registration-prior), or a model whose template is not ICT's.
absl::Status CheckRegistrationPrior(const LoadedModel& m,
                                    const IctModel* prior);

// A RegisterResponse sent back (UserMesh.registration) for a head of
// `user_vertices`: its face decoded as `m`'s template, the similarity and
// the per-vertex correspondence, checked by core's CheckCorrespondence.
// INVALID_ARGUMENT naming `field`.
absl::StatusOr<Registration> ParseRegistration(const LoadedModel& m,
                                               const v1::RegisterResponse& r,
                                               int64_t user_vertices,
                                               absl::string_view field,
                                               CallContext& call);

// Everything but the face's Draco bytes.
void FillRegisterResponse(const Registration& r, v1::RegisterResponse* out);

// Working memory a Register call reserves, bytes: 32 MiB + 512 bytes per
// head vertex, above the peak measured (scripts/memory-probe.py register:
// +19, +26 and +69 MiB for heads of 6,706, 26,534 and 105,550 vertices,
// against 35, 45 and 84 MiB reserved). The fixed part is the identity
// modes as doubles (16 MB) and the non-rigid solve's [6706, 6706] system;
// the per-vertex part the head's tree, copies and correspondences.
int64_t RegisterWorkingBytes(int64_t user_vertices);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_REGISTER_WIRE_H_
