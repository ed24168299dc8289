// facetune.v1 Retarget messages <-> core types (core/model/retarget_session.h),
// as server/wire.h does for the unary calls: decodes the meshes against the
// stream's model and copies options; RetargetSession checks the values.
#ifndef FACETUNE_SERVER_RETARGET_WIRE_H_
#define FACETUNE_SERVER_RETARGET_WIRE_H_

#include "absl/status/statusor.h"
#include "core/mesh/draco_codec.h"
#include "core/model/retarget_session.h"
#include "facetune/v1/facetune.pb.h"
#include "server/wire.h"

namespace facetune::server {

struct ParsedRetargetSession {
  Positions avatar;  // [V, 3] mm
  RetargetOptions options;
  DracoEncodeOptions output;
  bool latest_only = false;
};

// INVALID_ARGUMENT naming the field ("session.avatar: ...") for a mesh that
// does not decode or bad output options.
absl::StatusOr<ParsedRetargetSession> ParseRetargetSession(
    const LoadedModel& m, const v1::RetargetSession& session,
    CallContext& call);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_RETARGET_WIRE_H_
