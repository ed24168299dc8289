// facetune-loadgen's streaming mode (--streams): Retarget streams at a
// frame rate, the way live retargeting uses the service.
//
// For each level N of --streams, N streams open at once on one channel, each
// with the workload's content face as the avatar (and, with --style-neutral,
// that face as the performer's neutral), then send frames at --fps (0: as
// fast as flow control lets them), each stream starting at a random phase
// within one frame period (seed 1). Mesh frames (--frames mesh) alternate
// between the style mesh (or the template) and the content face; weight
// frames (--frames weights) carry seeded random weights in [0, 1] for every
// class but neutral. Per-frame latency is send to answer; frames sent during
// --warmup are not counted. A frame is lost when it is neither answered nor
// listed as dropped (latest_only), reordered when its answer comes after a
// later frame's.
#ifndef FACETUNE_BENCH_LOAD_GEN_STREAM_H_
#define FACETUNE_BENCH_LOAD_GEN_STREAM_H_

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "bench/latency_stats.h"
#include "bench/load_gen_options.h"
#include "bench/load_gen_workload.h"
#include "facetune/v1/facetune.grpc.pb.h"

namespace facetune::bench {

// Runs every --streams level --rounds times; prints a table and adds
// "streams" to `json`. FailedPrecondition when a level loses or reorders a
// frame or a stream ends with an error.
absl::Status RunStreamLevels(const LoadGenOptions& o, v1::FaceTune::Stub& stub,
                             const Workload& w, Json& json);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_STREAM_H_
