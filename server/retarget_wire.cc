#include "server/retarget_wire.h"

#include <utility>

#include "core/util/status_macros.h"

namespace facetune::server {

absl::StatusOr<ParsedRetargetSession> ParseRetargetSession(
    const LoadedModel& m, const v1::RetargetSession& session,
    CallContext& call) {
  ParsedRetargetSession p;
  ASSIGN_OR_RETURN(p.output, ParseOutputOptions(session.output()));
  ASSIGN_OR_RETURN(p.avatar,
                   DecodeMesh(m, session.avatar(), "session.avatar", call));
  RetargetOptions& o = p.options;
  if (session.has_performer_neutral()) {
    ASSIGN_OR_RETURN(o.performer_neutral,
                     DecodeMesh(m, session.performer_neutral(),
                                "session.performer_neutral", call));
  }
  if (session.support_set_case() == v1::RetargetSession::kSupportMm) {
    o.support_mm = session.support_mm();
  }
  if (session.alpha_set_case() == v1::RetargetSession::kAlpha) {
    o.alpha = session.alpha();
  }
  if (session.has_smoothing()) {
    OneEuroOptions f;
    const v1::Smoothing& s = session.smoothing();
    if (s.min_cutoff_hz() != 0) f.min_cutoff_hz = s.min_cutoff_hz();
    if (s.beta() != 0) f.beta = s.beta();
    if (s.d_cutoff_hz() != 0) f.d_cutoff_hz = s.d_cutoff_hz();
    o.smoothing = f;
  }
  if (session.fps() != 0) o.fps = session.fps();
  o.weight_names.assign(session.weight_names().begin(),
                        session.weight_names().end());
  p.latest_only = session.latest_only();
  return p;
}

}  // namespace facetune::server
