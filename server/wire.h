// The FaceTune messages <-> core types, for the service's handlers: Draco
// meshes checked against a served model's template, codes checked against
// its sizes, output options, and model descriptions. Every error is the
// client's (INVALID_ARGUMENT) and names the field and the expected topology,
// except failures to encode an output (INTERNAL). Stateless; thread-safe.
#ifndef FACETUNE_SERVER_WIRE_H_
#define FACETUNE_SERVER_WIRE_H_

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/draco_codec.h"
#include "core/model/face_model.h"
#include "facetune/v1/facetune.pb.h"
#include "server/metrics.h"
#include "server/model_repository.h"

namespace facetune::server {

double SecondsSince(std::chrono::steady_clock::time_point start);

// What one call decoded and encoded, for Metrics (not owned).
struct CallStats {
  Metrics* metrics;
  const char* rpc;  // method name, e.g. "Transfer"
  int64_t bytes_in = 0;
  int64_t bytes_out = 0;
};

// Runs `model_call` (one FaceModel method) and records its duration as the
// call's model time.
template <typename F>
auto TimedModelCall(CallStats& stats, F&& model_call) -> decltype(model_call()) {
  const auto start = std::chrono::steady_clock::now();
  auto result = model_call();
  stats.metrics->ModelTime(
      stats.rpc, std::chrono::duration<double>(
                     std::chrono::steady_clock::now() - start)
                     .count());
  return result;
}

// "the template of model 'ict' version 3: 6706 vertices, 13380 triangles"
std::string TopologyName(const LoadedModel& m);

// One Draco mesh of `m`'s topology, at most `max_bytes`; counts bytes and
// decode time into `stats`. `field` names it in errors.
absl::StatusOr<Positions> DecodeMesh(const LoadedModel& m, const v1::Mesh& mesh,
                                     absl::string_view field, int64_t max_bytes,
                                     CallStats& stats);
// At least one mesh; each as DecodeMesh, named field[i].
absl::StatusOr<std::vector<Positions>> DecodeMeshes(
    const LoadedModel& m,
    const google::protobuf::RepeatedPtrField<v1::Mesh>& meshes,
    absl::string_view field, int64_t max_bytes, CallStats& stats);

// A code of exactly `dim` finite values.
absl::StatusOr<std::vector<float>> CheckedCode(
    const google::protobuf::RepeatedField<float>& values, int64_t dim,
    absl::string_view field, const LoadedModel& m);
absl::StatusOr<FaceCodes> CheckedCodes(const v1::Codes& codes,
                                       absl::string_view field,
                                       const LoadedModel& m);

// Validated output options, before any heavy work.
absl::StatusOr<DracoEncodeOptions> OutputEncoding(const v1::OutputOptions& o);
// Appends one Draco mesh per face (INTERNAL if encoding fails).
absl::Status EncodeMeshes(const LoadedModel& m,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallStats& stats);

// Intensity: 1 when unset; must be finite.
absl::StatusOr<float> Alpha(bool set, float alpha);
// The neutral reference; not decoded (ignored) when alpha == 1.
absl::StatusOr<NeutralSource> Neutral(const LoadedModel& m,
                                      const v1::NeutralStyle& n, float alpha,
                                      int64_t max_bytes, CallStats& stats);

void SetRef(const LoadedModel& m, v1::ModelRef* ref);
void FillInfo(const LoadedModel& m, v1::ModelInfo* info);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_WIRE_H_
