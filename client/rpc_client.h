// FaceTuneClient: the facetune CLI's view of a facetune.v1.FaceTune server,
// over a stub it does not own (so tests can hand it a stub of an in-process
// server, and main() builds the channel: client/channel.h).
//
// Every call gets a fresh grpc::ClientContext with the per-attempt deadline
// and, when a token is set, "authorization: Bearer <token>" metadata. Calls
// that fail with UNAVAILABLE or RESOURCE_EXHAUSTED (the proto's "retry with
// backoff" codes) are retried up to RetryOptions.retries times with capped
// exponential backoff and jitter; every other code is returned at once.
// grpc::Status becomes absl::Status code for code, the message prefixed with
// the RPC's name.
//
// Meshes: files are read by extension (core/mesh/mesh_io.h) and sent in the
// service's wire form, positions only (docs/wire-format.md), so an input must
// have the model's template vertex order; the server checks the vertex count.
// Responses are decoded against the template of the concrete model version
// that served them (GetModel, fetched once per version and cached) and
// written by extension with the template's triangles.
//
// Thread-safety: all methods may be called concurrently (the stub is
// thread-safe; the template cache and the jitter generator are locked).
#ifndef FACETUNE_CLIENT_RPC_CLIENT_H_
#define FACETUNE_CLIENT_RPC_CLIENT_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>

#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh.h"
#include "facetune/v1/facetune.grpc.pb.h"

namespace facetune::client {

struct RetryOptions {
  // Further attempts after one that failed with UNAVAILABLE or
  // RESOURCE_EXHAUSTED; 0: none.
  int retries = 0;
  // Backoff before retry k (k = 0, 1, ...): min(max, initial * multiplier^k)
  // seconds, scaled by a factor drawn uniformly from [1 - jitter, 1].
  double initial_backoff_seconds = 0.2;
  double max_backoff_seconds = 10.0;
  double backoff_multiplier = 2.0;
  double jitter = 0.5;  // in [0, 1]
};

struct ClientOptions {
  // Deadline of each attempt, seconds; <= 0: none.
  double deadline_seconds = 60.0;
  // Bearer token; empty: no authorization metadata.
  std::string token;
  RetryOptions retry;
  // Position quantization of the meshes the client sends, bits in [0, 30]
  // (0 = raw float32, lossless; 15 = ~0.005 mm on a face).
  int input_position_bits = kDefaultPositionBits;
  // Entropy-code the quantized meshes sent (smaller, ~1.5 ms more CPU per
  // mesh between the two ends); false: fixed-width, as the server replies
  // by default.
  bool compact_inputs = false;
};

// The template of one concrete model version (GetModel).
struct ModelTemplate {
  v1::ModelInfo info;
  Mesh mesh;  // positions and the triangles of every mesh of this model
};

// grpc::Status -> absl::Status, code for code; `what` prefixes the message.
absl::Status FromGrpcStatus(const grpc::Status& status,
                            const std::string& what);

// Whether `code` is retried (UNAVAILABLE, RESOURCE_EXHAUSTED).
bool IsRetryable(absl::StatusCode code);

// The template mesh of a GetModel response (requested with the template),
// checked against its ModelInfo; the error names the model.
absl::StatusOr<Mesh> DecodeTemplate(const v1::GetModelResponse& response);

class FaceTuneClient {
 public:
  // `stub` must outlive the client.
  FaceTuneClient(v1::FaceTune::StubInterface* stub, ClientOptions options);

  const ClientOptions& options() const { return options_; }

  // Runs `attempt` with a fresh context per try (deadline, token) and the
  // retry policy. `what` names the call in error messages ("Transfer").
  absl::Status Call(
      const std::string& what,
      absl::FunctionRef<grpc::Status(grpc::ClientContext*)> attempt);

  // One RPC each, with Call()'s deadline, token and retries.
  absl::StatusOr<v1::EncodeResponse> Encode(const v1::EncodeRequest& request);
  absl::StatusOr<v1::DecodeResponse> Decode(const v1::DecodeRequest& request);
  absl::StatusOr<v1::TransferResponse> Transfer(
      const v1::TransferRequest& request);
  absl::StatusOr<v1::NeutralizeResponse> Neutralize(
      const v1::NeutralizeRequest& request);
  absl::StatusOr<v1::InterpolateResponse> Interpolate(
      const v1::InterpolateRequest& request);
  absl::StatusOr<v1::GenerateRigResponse> GenerateRig(
      const v1::GenerateRigRequest& request);
  absl::StatusOr<v1::ListModelsResponse> ListModels();
  absl::StatusOr<v1::GetModelResponse> GetModel(
      const v1::GetModelRequest& request);
  absl::StatusOr<v1::RegisterResponse> Register(
      const v1::RegisterRequest& request);

  // The template of `model`. A concrete version (> 0) is fetched once and
  // cached; version 0 asks the server which version is newest each time
  // (the answer is cached under that version).
  absl::StatusOr<std::shared_ptr<const ModelTemplate>> Template(
      const v1::ModelRef& model);

  // Reads a mesh file (by extension) and encodes its positions in the wire
  // form at options().input_position_bits. Errors name the file.
  //
  // STL stores a triangle soup, so its reader numbers vertices in order of
  // first appearance: for a .stl file the vertex order is restored from the
  // triangle list, which must be `model`'s template triangles in GetModel's
  // order (as `facetune models --template x.stl` and facetune's STL outputs
  // without an input face list write them); InvalidArgument otherwise.
  // Other formats keep the file's vertex order and need no template.
  // When `triangles` is given it receives the file's triangles (for STL the
  // template's), empty for a point cloud.
  absl::StatusOr<std::string> ReadWireMesh(const std::string& path,
                                           const v1::ModelRef& model,
                                           Triangles* triangles = nullptr);
  // Decodes `mesh` against `model`'s template (a concrete version, as a
  // response's ModelRef) and writes it to `path` by extension (atomically),
  // with `triangles` when non-empty (an input file's, so that an output
  // keeps its input's face list; vertex i of both is the same template
  // vertex), else the template's (GetModel's order: each triangle rotated
  // to start at its smallest index, sorted).
  absl::Status WriteWireMesh(const v1::Mesh& mesh, const v1::ModelRef& model,
                             const std::string& path,
                             const Triangles& triangles = Triangles());
  // The mesh WriteWireMesh writes (`what` names it in errors).
  absl::StatusOr<Mesh> DecodeWireMesh(const v1::Mesh& mesh,
                                      const v1::ModelRef& model,
                                      const std::string& what,
                                      const Triangles& triangles = Triangles());

  // A Retarget stream on `context` (which must outlive it), with the token
  // and no deadline: a stream lasts as long as its performance.
  std::unique_ptr<grpc::ClientReaderWriterInterface<v1::RetargetRequest,
                                                    v1::RetargetResponse>>
  OpenRetarget(grpc::ClientContext* context);
  // The backoff before retry `retry_index` (RetryOptions), seconds.
  double RetryBackoffSeconds(int retry_index) {
    return BackoffSeconds(retry_index);
  }

  // Attempts made so far (first tries and retries), for tests and reports.
  int64_t attempts() const { return attempts_.load(); }
  // Retries made so far.
  int64_t retries() const { return retries_.load(); }

 private:
  double BackoffSeconds(int retry_index);
  // One unary RPC of the stub through Call(); the response is cleared before
  // every attempt.
  template <typename Request, typename Response>
  absl::StatusOr<Response> Unary(
      const std::string& what,
      grpc::Status (v1::FaceTune::StubInterface::*method)(grpc::ClientContext*,
                                                          const Request&,
                                                          Response*),
      const Request& request);

  v1::FaceTune::StubInterface* const stub_;
  const ClientOptions options_;
  std::atomic<int64_t> attempts_{0};
  std::atomic<int64_t> retries_{0};

  absl::Mutex mu_;
  std::map<std::pair<std::string, int64_t>,
           std::shared_ptr<const ModelTemplate>>
      templates_ ABSL_GUARDED_BY(mu_);
  std::mt19937_64 rng_ ABSL_GUARDED_BY(mu_);
};

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_RPC_CLIENT_H_
