// facetune-loadgen's in-process baseline: FaceModel::Transfer on the same
// bundle and input as the server, called back to back, with the Draco
// decode of the request and encode of the response that the server does
// around it; and a sweep of the positions-only codec's options.
#ifndef FACETUNE_BENCH_LOAD_GEN_BASELINE_H_
#define FACETUNE_BENCH_LOAD_GEN_BASELINE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/latency_stats.h"
#include "bench/load_gen_options.h"
#include "bench/load_gen_workload.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "facetune/v1/facetune.grpc.pb.h"

namespace facetune::bench {

// The served model, loaded in this process.
struct BaselineModel {
  std::shared_ptr<const FaceModel> model;
  std::string bundle_path;
  BundleArchitecture architecture;
};

// o.bundle, else <o.model_repository>/<name>/<version>/model.ftb of `info`;
// InvalidArgument when neither is known or the bundle is not the served
// model (another vertex count).
absl::StatusOr<BaselineModel> LoadBaselineModel(const LoadGenOptions& o,
                                                const v1::ModelInfo& info);

struct BaselineResult {
  int round = 0;
  std::vector<double> model_ms;      // FaceModel::Transfer
  std::vector<double> decode_ms;     // the request, as the server decodes it
  std::vector<double> encode_ms;     // EncodeDraco of the output
  std::vector<double> model_cpu_ms;  // process CPU time of each model call
  // With --paired: the Transfer over gRPC right after each in-process call
  // (OK ones).
  std::vector<double> grpc_ms;
};

// Back-to-back in-process calls (decode, model, encode) for `seconds` after
// `warmup_calls` unrecorded ones, each after an untimed sleep of `gap_ms`.
// With `stub`, each is followed by one Transfer over gRPC (paired: both see
// the same machine conditions, but the server has been idle for one model
// call before each of its calls).
absl::StatusOr<BaselineResult> RunBaseline(const FaceModel& model,
                                           const Workload& w,
                                           v1::FaceTune::Stub* stub,
                                           double deadline_s, double seconds,
                                           int warmup_calls, double gap_ms);

// Positions-only encode and decode of `face` at several bits and speeds:
// what the server's Draco share would be with other encode options. Median
// of `reps` calls each, in microseconds; printed as a table, returned as
// JSON.
Json CodecSweep(const Positions& face, int reps);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LOAD_GEN_BASELINE_H_
