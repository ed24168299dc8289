// FaceTuneService: facetune.v1.FaceTune over a ModelRepository, with gRPC's
// callback API.
//
// Every handler does the same five steps: admit the call (UNAUTHENTICATED
// without the bearer token when one is configured, see server/auth.h;
// UNAVAILABLE while draining, RESOURCE_EXHAUSTED beyond max_inflight or when
// the memory budget cannot hold the request), look the model up, check the
// batch's size and reserve its working memory (RESOURCE_EXHAUSTED when the
// budget cannot hold it), parse the request (server/wire.h: Draco with the
// model's template), call one FaceModel method, encode the reply. Errors are
// absl::Status throughout and become a grpc::Status once, in the handler
// (ToGrpcStatus). Cancelled or expired calls are stopped before the model call.
//
// Admission runs on gRPC's callback thread; the rest of a call runs on the
// service's WorkerPool (`workers` threads), so gRPC's threads stay free for
// health checks and cancellations under load. Admitted calls beyond the
// workers wait in the pool's queue (bounded by max_inflight); their
// deadline is checked when a worker takes them.
//
// Every call, rejected ones included, is reported to the Telemetry given at
// construction (method, code, latency, mesh bytes; codec times; in-flight).
//
// Thread-safety: all methods may be called concurrently.
#ifndef FACETUNE_SERVER_FACETUNE_SERVICE_H_
#define FACETUNE_SERVER_FACETUNE_SERVICE_H_

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/status.h"
#include "core/data/ict_synth.h"
#include "core/util/limits.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "server/memory_budget.h"
#include "server/model_repository.h"
#include "server/telemetry.h"
#include "server/worker_pool.h"

namespace facetune::server {

class RetargetStream;

struct FaceTuneServiceOptions {
  // FaceTune calls executing at once (every RPC counts, ListModels and
  // GetModel included; health does not). Beyond it: RESOURCE_EXHAUSTED.
  // 0 rejects every call (tests); facetune-server requires >= 1.
  int max_inflight = 16;
  // Largest Draco mesh accepted, bytes (the decoder refuses more before
  // allocating).
  int64_t max_mesh_bytes = kMaxMeshBytes;
  // Bytes that admitted calls may hold at once (server/memory_budget.h): each
  // reserves its request's size when admitted and its batch's working memory
  // (FaceModel::BatchWorkingBytes) once its model is known. Beyond it:
  // RESOURCE_EXHAUSTED. Must hold one call of the largest message and batch
  // (facetune-server checks). server/README.md, "Memory", has the arithmetic
  // for a 1 GiB container.
  int64_t memory_budget_bytes = int64_t{384} << 20;
  // Threads that run admitted calls (decode, model, encode), >= 1.
  int workers = 2;
  // Run once on each worker thread, with its index (0 .. workers - 1), before
  // its first call (may be empty): facetune-server sets libtorch's intra-op
  // threads there, since OpenMP's thread count is per thread and workers
  // would otherwise use the default, and pins the worker to its CPUs
  // (--pin-workers, server/cpu_affinity.h).
  std::function<void(int worker)> worker_init;
  // Retarget streams open at once, >= 0 (0 refuses every stream). Beyond
  // it: RESOURCE_EXHAUSTED. An open stream holds its session (the avatar's
  // codes, ~0.3 MB; its rig for weight frames, ~4.3 MB for the ICT
  // template's 54 shapes) in the memory budget, and keeps its model version
  // alive across reloads: at most max_streams versions beyond the
  // repository's, each the memory of its loaded model (~53 MB for
  // models/ict-arkit, server/README.md "Retarget streams").
  int max_streams = 64;
  // ICT-FaceKit's identity model, the shape prior of Register
  // (core/data/face_registration.h); null: Register is FAILED_PRECONDITION.
  std::shared_ptr<const IctModel> registration_prior;
  // When not empty, every call must carry "authorization: Bearer <token>"
  // with this token, or it fails with UNAUTHENTICATED (server/auth.h).
  std::string bearer_token;
};

// absl::StatusCode -> grpc::StatusCode, code for code (the canonical codes).
grpc::Status ToGrpcStatus(const absl::Status& status);

class FaceTuneService final : public facetune::v1::FaceTune::CallbackService {
 public:
  // `repository` and `telemetry` (null: none) must outlive the service.
  FaceTuneService(const ModelRepository* repository,
                  FaceTuneServiceOptions options,
                  Telemetry* telemetry = nullptr);

  // From now on every new call fails with UNAVAILABLE (calls already
  // admitted finish); every open Retarget stream answers the frames it has
  // received and ends UNAVAILABLE (RetargetStream::Drain). Idempotent.
  void StartDraining();
  // Retarget streams open now.
  int open_streams() const;
  bool draining() const { return draining_.load(); }
  // Calls admitted and not finished.
  int inflight() const { return inflight_.load(); }
  // Calls that reached a handler, rejected ones included.
  int64_t calls_received() const { return calls_received_.load(); }
  // Bytes of the memory budget held by calls now.
  int64_t memory_in_use() const { return budget_.in_use(); }

  grpc::ServerUnaryReactor* Encode(grpc::CallbackServerContext* context,
                                   const v1::EncodeRequest* request,
                                   v1::EncodeResponse* response) override;
  grpc::ServerUnaryReactor* Decode(grpc::CallbackServerContext* context,
                                   const v1::DecodeRequest* request,
                                   v1::DecodeResponse* response) override;
  grpc::ServerUnaryReactor* Transfer(grpc::CallbackServerContext* context,
                                     const v1::TransferRequest* request,
                                     v1::TransferResponse* response) override;
  grpc::ServerUnaryReactor* Neutralize(
      grpc::CallbackServerContext* context,
      const v1::NeutralizeRequest* request,
      v1::NeutralizeResponse* response) override;
  grpc::ServerUnaryReactor* Interpolate(
      grpc::CallbackServerContext* context,
      const v1::InterpolateRequest* request,
      v1::InterpolateResponse* response) override;
  grpc::ServerUnaryReactor* GenerateRig(
      grpc::CallbackServerContext* context,
      const v1::GenerateRigRequest* request,
      v1::GenerateRigResponse* response) override;
  grpc::ServerUnaryReactor* ListModels(
      grpc::CallbackServerContext* context,
      const v1::ListModelsRequest* request,
      v1::ListModelsResponse* response) override;
  grpc::ServerUnaryReactor* GetModel(grpc::CallbackServerContext* context,
                                     const v1::GetModelRequest* request,
                                     v1::GetModelResponse* response) override;
  grpc::ServerBidiReactor<v1::RetargetRequest, v1::RetargetResponse>* Retarget(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* Register(grpc::CallbackServerContext* context,
                                     const v1::RegisterRequest* request,
                                     v1::RegisterResponse* response) override;

 private:
  class Admission;
  friend class RetargetStream;
  // The in-flight slot of one stream frame: false at max_inflight.
  bool TakeSlot();
  void GiveSlot();
  absl::Status InflightLimitError() const;
  void RegisterStream(const std::shared_ptr<RetargetStream>& stream);
  void UnregisterStream(const RetargetStream* stream);
  // The rejection of a new call (token, drain), OK to admit it.
  absl::Status CheckCaller(grpc::CallbackServerContext* context) const;
  // options_.registration_prior; null when the server has none.
  const IctModel* prior() const { return options_.registration_prior.get(); }

  // Admits the call (holding `request_bytes` of the budget), runs `body`
  // (absl::Status(CallContext&)) on the pool, finishes the reactor with its
  // status and reports the call as `rpc`.
  template <typename Body>
  grpc::ServerUnaryReactor* Run(const char* rpc,
                                grpc::CallbackServerContext* context,
                                size_t request_bytes, Body&& body);

  const ModelRepository* const repository_;
  const FaceTuneServiceOptions options_;
  NoTelemetry no_telemetry_;
  Telemetry* const telemetry_;  // never null
  std::atomic<int> inflight_{0};
  std::atomic<bool> draining_{false};
  std::atomic<int64_t> calls_received_{0};
  MemoryBudget budget_;
  mutable std::mutex streams_mu_;
  std::map<const RetargetStream*, std::weak_ptr<RetargetStream>> streams_;
  WorkerPool pool_;  // last: joined first, while the rest is alive
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_FACETUNE_SERVICE_H_
