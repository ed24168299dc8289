// Driving one facetune.v1 Retarget stream from the CLI: every frame sent,
// every answer handed over in order, and a stream that the server ends
// UNAVAILABLE (draining, or gone) reopened on the channel (any replica
// behind it) with the same model version, from the first frame not
// answered (the "facetune-next-frame" trailer).
#ifndef FACETUNE_CLIENT_RETARGET_STREAM_H_
#define FACETUNE_CLIENT_RETARGET_STREAM_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "client/rpc_client.h"
#include "facetune/v1/facetune.pb.h"

namespace facetune::client {

struct RetargetStats {
  int64_t frames_answered = 0;
  int64_t frames_dropped = 0;  // latest_only
  int resumes = 0;             // streams reopened after UNAVAILABLE
  double seconds = 0;          // first open to last answer
};

// Sends `session`, then `frames` (indices strictly increasing), calling
// `on_answer` with each answer and the concrete model that serves the
// stream. Reopens the stream after UNAVAILABLE or RESOURCE_EXHAUSTED, or
// CANCELLED by the server (a shutting-down server cancels what reaches it
// after its drain), up to the client's RetryOptions.retries times in all,
// with its backoff. An
// error of `on_answer` cancels the stream and is returned; so is the
// stream's final error, prefixed "Retarget: ".
absl::Status RunRetargetStream(
    FaceTuneClient& client, v1::RetargetSession session,
    const std::vector<v1::RetargetFrame>& frames,
    const std::function<absl::Status(const v1::RetargetFrameResult&,
                                     const v1::ModelRef&)>& on_answer,
    RetargetStats* stats);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_RETARGET_STREAM_H_
