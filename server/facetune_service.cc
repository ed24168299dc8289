#include "server/facetune_service.h"

#include <glog/logging.h>

#include <chrono>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "core/mesh/draco_codec.h"
#include "core/util/status_macros.h"
#include "server/auth.h"
#include "server/register_wire.h"
#include "server/retarget_stream.h"
#include "server/user_mesh_wire.h"
#include "server/wire.h"

namespace facetune::server {
namespace {

// Stops work for cancelled or expired calls.
absl::Status CheckAlive(grpc::CallbackServerContext* context) {
  const bool expired = context->deadline() <= std::chrono::system_clock::now();
  if (expired) {
    return absl::DeadlineExceededError("the call's deadline passed");
  }
  if (context->IsCancelled()) {
    return absl::CancelledError("the client cancelled the call");
  }
  return absl::OkStatus();
}

// The last `n` of `all`, moved out (and `all` keeps the rest).
std::vector<Positions> SplitTail(std::vector<Positions>& all, size_t n) {
  std::vector<Positions> tail(std::make_move_iterator(all.end() - n),
                              std::make_move_iterator(all.end()));
  all.resize(all.size() - n);
  return tail;
}

}  // namespace

// absl's canonical codes are gRPC's, value for value.
static_assert(static_cast<int>(absl::StatusCode::kInvalidArgument) ==
              grpc::StatusCode::INVALID_ARGUMENT);
static_assert(static_cast<int>(absl::StatusCode::kUnauthenticated) ==
              grpc::StatusCode::UNAUTHENTICATED);
static_assert(static_cast<int>(absl::StatusCode::kDataLoss) ==
              grpc::StatusCode::DATA_LOSS);

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  const grpc::StatusCode grpc_code =
      code >= grpc::StatusCode::CANCELLED &&
              code <= grpc::StatusCode::UNAUTHENTICATED
          ? static_cast<grpc::StatusCode>(code)
          : grpc::StatusCode::UNKNOWN;
  return grpc::Status(grpc_code, std::string(status.message()));
}

// Holds one in-flight slot and the request's bytes of the memory budget for
// the lifetime of a call.
class FaceTuneService::Admission {
 public:
  Admission(FaceTuneService* s, size_t request_bytes) : s_(s) {
    if (!s_->TakeSlot()) {
      status_ = s_->InflightLimitError();
      return;
    }
    absl::StatusOr<MemoryBudget::Reservation> memory =
        s_->budget_.Reserve(static_cast<int64_t>(request_bytes), "the request");
    if (!memory.ok()) {
      s_->GiveSlot();
      status_ = memory.status();
      return;
    }
    memory_ = *std::move(memory);
    held_ = true;
  }
  ~Admission() {
    if (held_) s_->GiveSlot();
  }
  const absl::Status& status() const { return status_; }

 private:
  FaceTuneService* const s_;
  absl::Status status_;
  MemoryBudget::Reservation memory_;
  bool held_ = false;
};

FaceTuneService::FaceTuneService(const ModelRepository* repository,
                                 FaceTuneServiceOptions options,
                                 Telemetry* telemetry)
    : repository_(repository),
      options_(std::move(options)),
      telemetry_(telemetry != nullptr ? telemetry : &no_telemetry_),
      budget_(options_.memory_budget_bytes),
      pool_(options_.workers, options_.worker_init) {}

bool FaceTuneService::TakeSlot() {
  if (inflight_.fetch_add(1) + 1 > options_.max_inflight) {
    inflight_.fetch_sub(1);
    return false;
  }
  telemetry_->AddInflight(1);
  return true;
}

void FaceTuneService::GiveSlot() {
  inflight_.fetch_sub(1);
  telemetry_->AddInflight(-1);
}

absl::Status FaceTuneService::InflightLimitError() const {
  return absl::ResourceExhaustedError(
      absl::StrCat("the server is at its in-flight limit (",
                   options_.max_inflight, " calls); retry with backoff"));
}

void FaceTuneService::StartDraining() {
  draining_.store(true);
  std::vector<std::shared_ptr<RetargetStream>> open;
  {
    std::lock_guard<std::mutex> lock(streams_mu_);
    for (const auto& [key, weak] : streams_) {
      if (auto s = weak.lock()) open.push_back(std::move(s));
    }
  }
  for (const auto& s : open) s->Drain();
}

int FaceTuneService::open_streams() const {
  std::lock_guard<std::mutex> lock(streams_mu_);
  return static_cast<int>(streams_.size());
}

void FaceTuneService::RegisterStream(
    const std::shared_ptr<RetargetStream>& stream) {
  std::lock_guard<std::mutex> lock(streams_mu_);
  streams_[stream.get()] = stream;
}

void FaceTuneService::UnregisterStream(const RetargetStream* stream) {
  std::lock_guard<std::mutex> lock(streams_mu_);
  streams_.erase(stream);
}

absl::Status FaceTuneService::CheckCaller(
    grpc::CallbackServerContext* context) const {
  if (!options_.bearer_token.empty()) {
    const auto& md = context->client_metadata();
    const auto it = md.find("authorization");
    RETURN_IF_ERROR(CheckBearerToken(
        it == md.end()
            ? absl::string_view()
            : absl::string_view(it->second.data(), it->second.size()),
        options_.bearer_token));
  }
  if (draining_.load()) {
    return absl::UnavailableError(
        "the server is draining (shutting down); retry on another replica");
  }
  return absl::OkStatus();
}

grpc::ServerBidiReactor<v1::RetargetRequest, v1::RetargetResponse>*
FaceTuneService::Retarget(grpc::CallbackServerContext* context) {
  calls_received_.fetch_add(1);
  absl::Status rejected = CheckCaller(context);
  if (rejected.ok() && open_streams() >= options_.max_streams) {
    rejected = absl::ResourceExhaustedError(absl::StrCat(
        "the server is at its open-stream limit (", options_.max_streams,
        " Retarget streams); retry with backoff or on another replica"));
  }
  return RetargetStream::Start(this, context, std::move(rejected));
}

template <typename Body>
grpc::ServerUnaryReactor* FaceTuneService::Run(
    const char* rpc, grpc::CallbackServerContext* context, size_t request_bytes,
    Body&& body) {
  const auto start = std::chrono::steady_clock::now();
  calls_received_.fetch_add(1);
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status rejected = CheckCaller(context);
  std::shared_ptr<Admission> admission;
  if (rejected.ok()) {
    admission = std::make_shared<Admission>(this, request_bytes);
    rejected = admission->status();
  }
  if (!rejected.ok()) {
    telemetry_->CallFinished(rpc, rejected.code(), SecondsSince(start), 0, 0);
    reactor->Finish(ToGrpcStatus(rejected));
    return reactor;
  }
  // The request, response and context live until Finish(); `body` captures
  // those pointers by value.
  pool_.Submit([this, rpc, start, context, reactor,
                admission = std::move(admission),
                body = std::forward<Body>(body)]() mutable {
    CallContext call{telemetry_, rpc, options_.max_mesh_bytes};
    call.budget = &budget_;
    absl::Status status = CheckAlive(context);
    if (status.ok()) status = body(call);
    call.working = MemoryBudget::Reservation();
    if (status.code() == absl::StatusCode::kInternal ||
        status.code() == absl::StatusCode::kUnknown) {
      LOG(ERROR) << "internal error in a call: " << status;
    }
    admission.reset();  // the slot is free before the client hears back
    telemetry_->CallFinished(rpc, status.code(), SecondsSince(start),
                             call.bytes_in, call.bytes_out);
    reactor->Finish(ToGrpcStatus(status));
  });
  return reactor;
}

grpc::ServerUnaryReactor* FaceTuneService::Encode(
    grpc::CallbackServerContext* context, const v1::EncodeRequest* request,
    v1::EncodeResponse* response) {
  return Run(
      "Encode", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const EncodeRequest req,
                         ParseEncode(*m, *request, call));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<FaceCodes> codes,
            TimedModelCall(call, [&] { return m->model->Encode(req); }));
        SetRef(*m, response->mutable_model());
        AppendCodes(codes, response->mutable_codes());
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Decode(
    grpc::CallbackServerContext* context, const v1::DecodeRequest* request,
    v1::DecodeResponse* response) {
  return Run(
      "Decode", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        const DecodeRequest req = ParseDecode(*request);
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<Positions> faces,
            TimedModelCall(call, [&] { return m->model->Decode(req); }));
        SetRef(*m, response->mutable_model());
        return EncodeMeshes(*m, faces, output, response->mutable_meshes(),
                            call);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Transfer(
    grpc::CallbackServerContext* context, const v1::TransferRequest* request,
    v1::TransferResponse* response) {
  return Run(
      "Transfer", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        ASSIGN_OR_RETURN(TransferRequest req,
                         ParseTransfer(*m, *request, call));
        ASSIGN_OR_RETURN(const std::vector<UserFace> users,
                         ParseUserMeshes(*m, request->user_contents(),
                                         "user_contents", prior(), call));
        for (const UserFace& u : users) {
          req.contents.push_back(u.registration.face);
        }
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(TransferResult out, TimedModelCall(call, [&] {
                           return m->model->Transfer(req);
                         }));
        SetRef(*m, response->mutable_model());
        if (request->return_codes())
          AppendCodes(out.codes, response->mutable_codes());
        std::vector<Positions> user_results =
            SplitTail(out.faces, users.size());
        RETURN_IF_ERROR(AppendUserMeshes(*m, users, user_results, output,
                                         response->mutable_user_meshes(),
                                         call));
        return EncodeMeshes(*m, out.faces, output, response->mutable_meshes(),
                            call);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Neutralize(
    grpc::CallbackServerContext* context, const v1::NeutralizeRequest* request,
    v1::NeutralizeResponse* response) {
  return Run(
      "Neutralize", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        ASSIGN_OR_RETURN(NeutralizeRequest req,
                         ParseNeutralize(*m, *request, call));
        ASSIGN_OR_RETURN(const std::vector<UserFace> users,
                         ParseUserMeshes(*m, request->user_meshes(),
                                         "user_meshes", prior(), call));
        for (const UserFace& u : users) {
          req.meshes.push_back(u.registration.face);
        }
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(std::vector<Positions> out, TimedModelCall(call, [&] {
                           return m->model->Neutralize(req);
                         }));
        SetRef(*m, response->mutable_model());
        std::vector<Positions> user_results = SplitTail(out, users.size());
        RETURN_IF_ERROR(AppendUserMeshes(*m, users, user_results, output,
                                         response->mutable_user_meshes(),
                                         call));
        return EncodeMeshes(*m, out, output, response->mutable_meshes(), call);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Interpolate(
    grpc::CallbackServerContext* context, const v1::InterpolateRequest* request,
    v1::InterpolateResponse* response) {
  return Run(
      "Interpolate", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        ASSIGN_OR_RETURN(const InterpolateRequest req,
                         ParseInterpolate(*m, *request, call));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<Positions> out,
            TimedModelCall(call, [&] { return m->model->Interpolate(req); }));
        SetRef(*m, response->mutable_model());
        return EncodeMeshes(*m, out, output, response->mutable_meshes(), call);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::GenerateRig(
    grpc::CallbackServerContext* context, const v1::GenerateRigRequest* request,
    v1::GenerateRigResponse* response) {
  return Run(
      "GenerateRig", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        ASSIGN_OR_RETURN(const int64_t batch, BatchFaces(*m, *request));
        RETURN_IF_ERROR(ReserveWorkingMemory(*m, batch, call));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        ASSIGN_OR_RETURN(GenerateRigRequest req,
                         ParseGenerateRig(*m, *request, call));
        std::vector<UserFace> user;
        if (request->has_user_face()) {
          google::protobuf::RepeatedPtrField<v1::UserMesh> one;
          *one.Add() = request->user_face();
          ASSIGN_OR_RETURN(
              user, ParseUserMeshes(*m, one, "user_face", prior(), call));
          req.face = user[0].registration.face;
        }
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(std::vector<Positions> out, TimedModelCall(call, [&] {
                           return m->model->GenerateRig(req);
                         }));
        SetRef(*m, response->mutable_model());
        const std::vector<std::string>& names =
            req.expressions.empty() ? m->model->expressions() : req.expressions;
        const Triangles* triangles = &m->model->template_mesh().triangles;
        if (!user.empty()) {
          ASSIGN_OR_RETURN(out, CarryToUser(*m, user[0], out));
          triangles = &user[0].head.triangles;
        }
        if (request->has_glb()) {
          // The .glb is in metres from millimetres: a user mesh's positions
          // in its frame, in millimetres by its unit.
          if (!user.empty()) {
            const double unit = UserUnitsPerMm(user[0].registration.to_user);
            for (Positions& p : out) p /= static_cast<float>(unit);
          }
          RigExportOptions glb = ParseGlbOptions(request->glb());
          if (!user.empty()) glb.corner_uvs = user[0].corner_uvs;
          ASSIGN_OR_RETURN(*response->mutable_glb(),
                           ExportRigGlb(names, out, *triangles, glb));
          call.bytes_out += static_cast<int64_t>(response->glb().size());
          return absl::OkStatus();
        }
        google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
        RETURN_IF_ERROR(EncodeMeshes(*triangles, out, output, &meshes, call));
        for (int i = 0; i < meshes.size(); ++i) {
          v1::RigShape* shape = response->add_shapes();
          shape->set_expression(names[i]);
          *shape->mutable_mesh() = std::move(meshes[i]);
        }
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Register(
    grpc::CallbackServerContext* context, const v1::RegisterRequest* request,
    v1::RegisterResponse* response) {
  return Run(
      "Register", context, request->ByteSizeLong(),
      [this, context, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const auto m,
                         FindModel(*repository_, request->model()));
        RETURN_IF_ERROR(CheckRegistrationPrior(*m, prior()));
        ASSIGN_OR_RETURN(const DracoEncodeOptions output,
                         ParseOutputOptions(request->output()));
        ASSIGN_OR_RETURN(ParsedRegister req, ParseRegister(*request, call));
        ASSIGN_OR_RETURN(
            call.working,
            budget_.Reserve(RegisterWorkingBytes(req.head.num_vertices()),
                            "the registration"));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(const Registration r, TimedModelCall(call, [&] {
                           return RegisterFace(*prior(), req.head, req.options);
                         }));
        SetRef(*m, response->mutable_model());
        FillRegisterResponse(r, response);
        google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
        RETURN_IF_ERROR(EncodeMeshes(*m, {r.face}, output, &meshes, call));
        *response->mutable_face() = std::move(meshes[0]);
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::ListModels(
    grpc::CallbackServerContext* context, const v1::ListModelsRequest* request,
    v1::ListModelsResponse* response) {
  return Run("ListModels", context, request->ByteSizeLong(),
             [this, response](CallContext& /*call*/) -> absl::Status {
               const std::shared_ptr<const ModelRepository::Snapshot> snap =
                   repository_->snapshot();
               for (const auto& [name, versions] : *snap) {
                 for (auto v = versions.rbegin(); v != versions.rend(); ++v) {
                   FillInfo(*v->second, response->add_models());
                 }
               }
               for (const ModelLoadFailure& f : *repository_->failures()) {
                 FillFailure(f, response->add_failures());
               }
               return absl::OkStatus();
             });
}

grpc::ServerUnaryReactor* FaceTuneService::GetModel(
    grpc::CallbackServerContext* context, const v1::GetModelRequest* request,
    v1::GetModelResponse* response) {
  return Run(
      "GetModel", context, request->ByteSizeLong(),
      [this, request, response](CallContext& call) -> absl::Status {
        ASSIGN_OR_RETURN(const std::shared_ptr<const LoadedModel> m,
                         FindModel(*repository_, request->model()));
        FillInfo(*m, response->mutable_info());
        if (!request->omit_template()) {
          response->mutable_template_mesh()->set_draco(m->template_draco);
          call.bytes_out += static_cast<int64_t>(m->template_draco.size());
        }
        if (request->template_glb()) {
          response->set_template_glb(m->template_glb);
          call.bytes_out += static_cast<int64_t>(m->template_glb.size());
        }
        return absl::OkStatus();
      });
}

}  // namespace facetune::server
