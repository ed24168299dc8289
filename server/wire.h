// The FaceTune messages <-> core types, for the service's handlers.
//
// Parse*() maps a whole request, oneofs included, to FaceModel's request
// struct (core/model/model_requests.h): it decodes the Draco meshes against
// the served model's template and copies codes and scalars. It checks only
// what the wire itself defines: a oneof that must be set, an enum value, and
// a mesh's bytes, which the decoder refuses when they are not a mesh of the
// template (corrupt, another vertex count or other triangles). FaceModel
// checks the values (finite positions, code sizes, alpha, t, names), naming
// the same fields. A Draco error is the client's (INVALID_ARGUMENT) and names
// the field and the expected topology; failing to encode an output is
// INTERNAL. Stateless; thread-safe.
#ifndef FACETUNE_SERVER_WIRE_H_
#define FACETUNE_SERVER_WIRE_H_

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/data/rig_export.h"
#include "core/mesh/draco_codec.h"
#include "core/model/face_model.h"
#include "facetune/v1/facetune.pb.h"
#include "server/memory_budget.h"
#include "server/model_repository.h"
#include "server/telemetry.h"

namespace facetune::server {

double SecondsSince(std::chrono::steady_clock::time_point start);

// One call's limits and what it decoded and encoded, for Telemetry.
struct CallContext {
  Telemetry* telemetry;    // not owned, never null
  const char* rpc;         // method name, e.g. "Transfer"
  int64_t max_mesh_bytes;  // largest Draco mesh accepted
  int64_t bytes_in = 0;
  int64_t bytes_out = 0;
  MemoryBudget* budget = nullptr;  // not owned; null: no budget
  // The batch's working memory (ReserveWorkingMemory), held until the call
  // ends.
  MemoryBudget::Reservation working = {};
};

// The faces (or shapes) a request runs through the model, checked against
// the batch limits (CheckBatchSize, kMaxRigShapes) before anything is
// decoded: INVALID_ARGUMENT naming the field beyond them. A Transfer as a
// change and an Interpolate count their two extra faces.
absl::StatusOr<int64_t> BatchFaces(const v1::EncodeRequest& r);
absl::StatusOr<int64_t> BatchFaces(const v1::DecodeRequest& r);
absl::StatusOr<int64_t> BatchFaces(const v1::TransferRequest& r);
absl::StatusOr<int64_t> BatchFaces(const v1::NeutralizeRequest& r);
absl::StatusOr<int64_t> BatchFaces(const v1::InterpolateRequest& r);
absl::StatusOr<int64_t> BatchFaces(const LoadedModel& m,
                                   const v1::GenerateRigRequest& r);

// At most this many UserMesh in one call: each may be registered in the
// call (seconds each), so more belong in several calls. INVALID_ARGUMENT
// naming `field` beyond it, before anything is decoded.
inline constexpr int kMaxUserMeshes = 16;
absl::Status CheckUserMeshCount(int count, absl::string_view field);

// Reserves `m`'s FaceModel::BatchWorkingBytes(faces) in call.budget (when
// there is one) until the call ends; RESOURCE_EXHAUSTED when the budget
// cannot hold it now.
absl::Status ReserveWorkingMemory(const LoadedModel& m, int64_t faces,
                                  CallContext& call);

// Runs `model_call` (one FaceModel operation) and records its duration as
// the call's model time.
template <typename F>
auto TimedModelCall(CallContext& call, F&& model_call)
    -> decltype(model_call()) {
  const auto start = std::chrono::steady_clock::now();
  auto result = model_call();
  call.telemetry->ModelTime(call.rpc, SecondsSince(start));
  return result;
}

// The model of a ModelRef (repository.Get). While nothing is loaded the
// server is not ready: UNAVAILABLE (retry elsewhere) rather than NOT_FOUND.
absl::StatusOr<std::shared_ptr<const LoadedModel>> FindModel(
    const ModelRepository& repository, const v1::ModelRef& ref);

// One Draco mesh of `m`'s topology. Any failure to decode is the client's:
// INVALID_ARGUMENT (a checksum mismatch, DataLoss in the codec, included),
// naming `field` and the topology. FaceModel checks the coordinates.
absl::StatusOr<Positions> DecodeMesh(const LoadedModel& m, const v1::Mesh& mesh,
                                     absl::string_view field,
                                     CallContext& call);

absl::StatusOr<EncodeRequest> ParseEncode(const LoadedModel& m,
                                          const v1::EncodeRequest& request,
                                          CallContext& call);
DecodeRequest ParseDecode(const v1::DecodeRequest& request);
absl::StatusOr<TransferRequest> ParseTransfer(
    const LoadedModel& m, const v1::TransferRequest& request,
    CallContext& call);
absl::StatusOr<NeutralizeRequest> ParseNeutralize(
    const LoadedModel& m, const v1::NeutralizeRequest& request,
    CallContext& call);
absl::StatusOr<InterpolateRequest> ParseInterpolate(
    const LoadedModel& m, const v1::InterpolateRequest& request,
    CallContext& call);
absl::StatusOr<GenerateRigRequest> ParseGenerateRig(
    const LoadedModel& m, const v1::GenerateRigRequest& request,
    CallContext& call);

// GenerateRigRequest.glb as the export's options (every value is valid).
RigExportOptions ParseGlbOptions(const v1::GlbOptions& options);

// Validated output options, before any heavy work.
absl::StatusOr<DracoEncodeOptions> ParseOutputOptions(
    const v1::OutputOptions& o);

// Appends one Draco mesh per face (INTERNAL if encoding fails): with
// `triangles` unless `e` is positions only, in the faces' vertex order.
absl::Status EncodeMeshes(const Triangles& triangles,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallContext& call);
// The same with `m`'s template triangles.
absl::Status EncodeMeshes(const LoadedModel& m,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallContext& call);
void AppendCodes(const std::vector<FaceCodes>& codes,
                 google::protobuf::RepeatedPtrField<v1::Codes>* out);

void SetRef(const LoadedModel& m, v1::ModelRef* ref);
void FillInfo(const LoadedModel& m, v1::ModelInfo* info);
void FillFailure(const ModelLoadFailure& f, v1::ModelLoadFailure* out);

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_WIRE_H_
