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

// Everything but the face's Draco bytes.
void FillRegisterResponse(const Registration& r, v1::RegisterResponse* out);

// Working memory a Register call reserves, bytes: the non-rigid solve's
// sparse system for the template (~26,800 unknowns), the identity modes as
// doubles and the user mesh's tree and correspondences.
int64_t RegisterWorkingBytes(int64_t user_vertices);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_REGISTER_WIRE_H_
