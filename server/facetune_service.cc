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
#include "server/wire.h"

namespace facetune::server {
namespace {

// The model of a ModelRef. While nothing is loaded the server is not ready:
// UNAVAILABLE (retry elsewhere) rather than NOT_FOUND.
absl::StatusOr<std::shared_ptr<const LoadedModel>> FindModel(
    const ModelRepository& repository, const v1::ModelRef& ref) {
  if (!ref.name().empty() && repository.size() == 0) {
    return absl::UnavailableError(
        "no model is loaded yet: the server is not ready; retry, preferably "
        "on another replica");
  }
  return repository.Get(ref.name(), ref.version());
}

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

}  // namespace

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  grpc::StatusCode code = grpc::StatusCode::UNKNOWN;
  switch (status.code()) {
    case absl::StatusCode::kOk:
      code = grpc::StatusCode::OK;
      break;
    case absl::StatusCode::kCancelled:
      code = grpc::StatusCode::CANCELLED;
      break;
    case absl::StatusCode::kUnknown:
      code = grpc::StatusCode::UNKNOWN;
      break;
    case absl::StatusCode::kInvalidArgument:
      code = grpc::StatusCode::INVALID_ARGUMENT;
      break;
    case absl::StatusCode::kDeadlineExceeded:
      code = grpc::StatusCode::DEADLINE_EXCEEDED;
      break;
    case absl::StatusCode::kNotFound:
      code = grpc::StatusCode::NOT_FOUND;
      break;
    case absl::StatusCode::kAlreadyExists:
      code = grpc::StatusCode::ALREADY_EXISTS;
      break;
    case absl::StatusCode::kPermissionDenied:
      code = grpc::StatusCode::PERMISSION_DENIED;
      break;
    case absl::StatusCode::kResourceExhausted:
      code = grpc::StatusCode::RESOURCE_EXHAUSTED;
      break;
    case absl::StatusCode::kFailedPrecondition:
      code = grpc::StatusCode::FAILED_PRECONDITION;
      break;
    case absl::StatusCode::kAborted:
      code = grpc::StatusCode::ABORTED;
      break;
    case absl::StatusCode::kOutOfRange:
      code = grpc::StatusCode::OUT_OF_RANGE;
      break;
    case absl::StatusCode::kUnimplemented:
      code = grpc::StatusCode::UNIMPLEMENTED;
      break;
    case absl::StatusCode::kInternal:
      code = grpc::StatusCode::INTERNAL;
      break;
    case absl::StatusCode::kUnavailable:
      code = grpc::StatusCode::UNAVAILABLE;
      break;
    case absl::StatusCode::kDataLoss:
      code = grpc::StatusCode::DATA_LOSS;
      break;
    case absl::StatusCode::kUnauthenticated:
      code = grpc::StatusCode::UNAUTHENTICATED;
      break;
    default:
      code = grpc::StatusCode::UNKNOWN;
      break;
  }
  return grpc::Status(code, std::string(status.message()));
}

// Holds one in-flight slot for the lifetime of a call.
class FaceTuneService::Admission {
 public:
  explicit Admission(FaceTuneService* s) : s_(s) {
    if (s_->draining_.load()) {
      status_ = absl::UnavailableError(
          "the server is draining (shutting down); retry on another replica");
      return;
    }
    if (s_->inflight_.fetch_add(1) + 1 > s_->options_.max_inflight) {
      s_->inflight_.fetch_sub(1);
      status_ = absl::ResourceExhaustedError(absl::StrCat(
          "the server is at its in-flight limit (", s_->options_.max_inflight,
          " calls); retry with backoff"));
      return;
    }
    held_ = true;
    s_->metrics_->AddInflight(1);
  }
  ~Admission() {
    if (!held_) return;
    s_->inflight_.fetch_sub(1);
    s_->metrics_->AddInflight(-1);
  }
  const absl::Status& status() const { return status_; }

 private:
  FaceTuneService* const s_;
  absl::Status status_;
  bool held_ = false;
};

FaceTuneService::FaceTuneService(const ModelRepository* repository,
                                 FaceTuneServiceOptions options,
                                 Metrics* metrics)
    : repository_(repository),
      options_(std::move(options)),
      metrics_(metrics != nullptr ? metrics : &no_metrics_),
      pool_(options_.workers, options_.worker_init) {}

void FaceTuneService::StartDraining() { draining_.store(true); }

template <typename Body>
grpc::ServerUnaryReactor* FaceTuneService::Run(
    const char* rpc, grpc::CallbackServerContext* context, Body&& body) {
  const auto start = std::chrono::steady_clock::now();
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  absl::Status rejected;
  if (!options_.bearer_token.empty()) {
    const auto& md = context->client_metadata();
    const auto it = md.find("authorization");
    rejected = CheckBearerToken(
        it == md.end()
            ? absl::string_view()
            : absl::string_view(it->second.data(), it->second.size()),
        options_.bearer_token);
  }
  std::shared_ptr<Admission> admission;
  if (rejected.ok()) {
    admission = std::make_shared<Admission>(this);
    rejected = admission->status();
  }
  if (!rejected.ok()) {
    metrics_->CallFinished(rpc, rejected.code(), SecondsSince(start), 0, 0);
    reactor->Finish(ToGrpcStatus(rejected));
    return reactor;
  }
  // The request, response and context live until Finish(); `body` captures
  // those pointers by value.
  pool_.Submit([this, rpc, start, context, reactor,
                admission = std::move(admission),
                body = std::forward<Body>(body)]() mutable {
    CallStats stats{metrics_, rpc};
    absl::Status status = CheckAlive(context);
    if (status.ok()) status = body(stats);
    if (status.code() == absl::StatusCode::kInternal ||
        status.code() == absl::StatusCode::kUnknown) {
      LOG(ERROR) << "internal error in a call: " << status;
    }
    admission.reset();  // the slot is free before the client hears back
    metrics_->CallFinished(rpc, status.code(), SecondsSince(start),
                           stats.bytes_in, stats.bytes_out);
    reactor->Finish(ToGrpcStatus(status));
  });
  return reactor;
}

// Shorthands inside handlers.
#define FACETUNE_MODEL_OR_RETURN(var, ref)                       \
  ASSIGN_OR_RETURN(const std::shared_ptr<const LoadedModel> var, \
                   FindModel(*repository_, (ref)));              \
  SetRef(*var, response->mutable_model())

grpc::ServerUnaryReactor* FaceTuneService::Encode(
    grpc::CallbackServerContext* context, const v1::EncodeRequest* request,
    v1::EncodeResponse* response) {
  return Run(
      "Encode", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(std::vector<Positions> faces,
                         DecodeMeshes(*m, request->meshes(), "meshes",
                                      options_.max_mesh_bytes, stats));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const facetune::Codes codes,
            TimedModelCall(stats, [&] { return m->model->Encode(faces); }));
        for (size_t i = 0; i < codes.content.size(); ++i) {
          v1::Codes* c = response->add_codes();
          c->mutable_content()->Add(codes.content[i].begin(),
                                    codes.content[i].end());
          c->mutable_style()->Add(codes.style[i].begin(), codes.style[i].end());
        }
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Decode(
    grpc::CallbackServerContext* context, const v1::DecodeRequest* request,
    v1::DecodeResponse* response) {
  return Run(
      "Decode", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                         OutputEncoding(request->output()));
        if (request->codes().empty()) {
          return absl::InvalidArgumentError(
              "codes: at least one code is required");
        }
        facetune::Codes codes;
        for (int i = 0; i < request->codes_size(); ++i) {
          ASSIGN_OR_RETURN(FaceCodes c,
                           CheckedCodes(request->codes(i),
                                        absl::StrCat("codes[", i, "]"), *m));
          codes.content.push_back(std::move(c.content));
          codes.style.push_back(std::move(c.style));
        }
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<Positions> faces,
            TimedModelCall(stats, [&] { return m->model->Decode(codes); }));
        return EncodeMeshes(*m, faces, enc, response->mutable_meshes(), stats);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Transfer(
    grpc::CallbackServerContext* context, const v1::TransferRequest* request,
    v1::TransferResponse* response) {
  return Run(
      "Transfer", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                         OutputEncoding(request->output()));
        ASSIGN_OR_RETURN(
            const float alpha,
            Alpha(request->alpha_set_case() == v1::TransferRequest::kAlpha,
                  request->alpha()));
        ASSIGN_OR_RETURN(std::vector<Positions> contents,
                         DecodeMeshes(*m, request->contents(), "contents",
                                      options_.max_mesh_bytes, stats));
        StyleSource style;
        const v1::Style& s = request->style();
        switch (s.source_case()) {
          case v1::Style::kMesh: {
            ASSIGN_OR_RETURN(Positions p,
                             DecodeMesh(*m, s.mesh(), "style.mesh",
                                        options_.max_mesh_bytes, stats));
            style = StyleFromMesh{std::move(p)};
            break;
          }
          case v1::Style::kCode: {
            ASSIGN_OR_RETURN(
                std::vector<float> c,
                CheckedCode(s.code().values(), m->model->style_dim(),
                            "style.code.values", *m));
            style = StyleFromCode{std::move(c)};
            break;
          }
          case v1::Style::kExpression:
            style = StyleFromClass{s.expression()};
            break;
          case v1::Style::kChange: {
            StyleFromChange change;
            ASSIGN_OR_RETURN(
                change.face,
                DecodeMesh(*m, s.change().face(), "style.change.face",
                           options_.max_mesh_bytes, stats));
            ASSIGN_OR_RETURN(
                change.neutral,
                DecodeMesh(*m, s.change().neutral(), "style.change.neutral",
                           options_.max_mesh_bytes, stats));
            if (s.change().support_set_case() == v1::StyleChange::kSupportMm) {
              change.support_mm = s.change().support_mm();
            }
            style = std::move(change);
            break;
          }
          default:
            return absl::InvalidArgumentError(
                "style is required: set style.mesh, style.code, "
                "style.expression or style.change");
        }
        ASSIGN_OR_RETURN(NeutralSource neutral,
                         Neutral(*m, request->neutral(), alpha,
                                 options_.max_mesh_bytes, stats));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(const FacesWithCodes out, TimedModelCall(stats, [&] {
                           return m->model->TransferWithCodes(contents, style,
                                                              alpha, neutral);
                         }));
        if (request->return_codes()) {
          for (size_t i = 0; i < out.codes.content.size(); ++i) {
            v1::Codes* c = response->add_codes();
            c->mutable_content()->Add(out.codes.content[i].begin(),
                                      out.codes.content[i].end());
            c->mutable_style()->Add(out.codes.style[i].begin(),
                                    out.codes.style[i].end());
          }
        }
        return EncodeMeshes(*m, out.faces, enc, response->mutable_meshes(),
                            stats);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Neutralize(
    grpc::CallbackServerContext* context, const v1::NeutralizeRequest* request,
    v1::NeutralizeResponse* response) {
  return Run(
      "Neutralize", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                         OutputEncoding(request->output()));
        ASSIGN_OR_RETURN(std::vector<Positions> faces,
                         DecodeMeshes(*m, request->meshes(), "meshes",
                                      options_.max_mesh_bytes, stats));
        // alpha 0 is never 1: the neutral is always used here.
        ASSIGN_OR_RETURN(NeutralSource neutral,
                         Neutral(*m, request->neutral(), 0.0f,
                                 options_.max_mesh_bytes, stats));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(const std::vector<Positions> out,
                         TimedModelCall(stats, [&] {
                           return m->model->Neutralize(faces, neutral);
                         }));
        return EncodeMeshes(*m, out, enc, response->mutable_meshes(), stats);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::Interpolate(
    grpc::CallbackServerContext* context, const v1::InterpolateRequest* request,
    v1::InterpolateResponse* response) {
  return Run(
      "Interpolate", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                         OutputEncoding(request->output()));
        InterpolationSpace space;
        switch (request->space()) {
          case v1::INTERPOLATION_SPACE_CONTENT:
            space = InterpolationSpace::kContent;
            break;
          case v1::INTERPOLATION_SPACE_STYLE:
            space = InterpolationSpace::kStyle;
            break;
          case v1::INTERPOLATION_SPACE_BOTH:
            space = InterpolationSpace::kBoth;
            break;
          default:
            return absl::InvalidArgumentError(
                absl::StrCat("space must be INTERPOLATION_SPACE_CONTENT, "
                             "_STYLE or _BOTH, got ",
                             static_cast<int>(request->space())));
        }
        if (request->t().empty()) {
          return absl::InvalidArgumentError(
              "t: at least one value is required");
        }
        for (int i = 0; i < request->t_size(); ++i) {
          if (!std::isfinite(request->t(i))) {
            return absl::InvalidArgumentError(
                absl::StrCat("t[", i, "] is not finite"));
          }
        }
        FaceSource ends[2];
        const v1::Endpoint* endpoints[2] = {&request->start(), &request->end()};
        const char* names[2] = {"start", "end"};
        for (int k = 0; k < 2; ++k) {
          switch (endpoints[k]->source_case()) {
            case v1::Endpoint::kMesh: {
              ASSIGN_OR_RETURN(Positions p,
                               DecodeMesh(*m, endpoints[k]->mesh(),
                                          absl::StrCat(names[k], ".mesh"),
                                          options_.max_mesh_bytes, stats));
              ends[k] = std::move(p);
              break;
            }
            case v1::Endpoint::kCodes: {
              ASSIGN_OR_RETURN(
                  FaceCodes c,
                  CheckedCodes(endpoints[k]->codes(),
                               absl::StrCat(names[k], ".codes"), *m));
              ends[k] = std::move(c);
              break;
            }
            default:
              return absl::InvalidArgumentError(
                  absl::StrCat(names[k], " is required: set ", names[k],
                               ".mesh or ", names[k], ".codes"));
          }
        }
        const std::vector<float> t(request->t().begin(), request->t().end());
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<Positions> out, TimedModelCall(stats, [&] {
              return m->model->Interpolate(ends[0], ends[1], t, space);
            }));
        return EncodeMeshes(*m, out, enc, response->mutable_meshes(), stats);
      });
}

grpc::ServerUnaryReactor* FaceTuneService::GenerateRig(
    grpc::CallbackServerContext* context, const v1::GenerateRigRequest* request,
    v1::GenerateRigResponse* response) {
  return Run(
      "GenerateRig", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        FACETUNE_MODEL_OR_RETURN(m, request->model());
        ASSIGN_OR_RETURN(const DracoEncodeOptions enc,
                         OutputEncoding(request->output()));
        ASSIGN_OR_RETURN(
            const float alpha,
            Alpha(request->alpha_set_case() == v1::GenerateRigRequest::kAlpha,
                  request->alpha()));
        if (!request->has_face()) {
          return absl::InvalidArgumentError("face is required");
        }
        ASSIGN_OR_RETURN(const Positions face,
                         DecodeMesh(*m, request->face(), "face",
                                    options_.max_mesh_bytes, stats));
        std::vector<std::string> expressions(request->expressions().begin(),
                                             request->expressions().end());
        ASSIGN_OR_RETURN(NeutralSource neutral,
                         Neutral(*m, request->neutral(), alpha,
                                 options_.max_mesh_bytes, stats));
        RETURN_IF_ERROR(CheckAlive(context));
        ASSIGN_OR_RETURN(
            const std::vector<Positions> out, TimedModelCall(stats, [&] {
              return m->model->GenerateRig(face, expressions, alpha, neutral);
            }));
        if (expressions.empty()) expressions = m->model->expressions();
        google::protobuf::RepeatedPtrField<v1::Mesh> meshes;
        RETURN_IF_ERROR(EncodeMeshes(*m, out, enc, &meshes, stats));
        for (int i = 0; i < meshes.size(); ++i) {
          v1::RigShape* shape = response->add_shapes();
          shape->set_expression(expressions[i]);
          *shape->mutable_mesh() = std::move(meshes[i]);
        }
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::ListModels(
    grpc::CallbackServerContext* context, const v1::ListModelsRequest* request,
    v1::ListModelsResponse* response) {
  return Run(
      "ListModels", context,
      [this, context, request, response](CallStats& /*stats*/) -> absl::Status {
        const std::shared_ptr<const ModelRepository::Snapshot> snap =
            repository_->snapshot();
        for (const auto& [name, versions] : *snap) {
          for (auto v = versions.rbegin(); v != versions.rend(); ++v) {
            FillInfo(*v->second, response->add_models());
          }
        }
        return absl::OkStatus();
      });
}

grpc::ServerUnaryReactor* FaceTuneService::GetModel(
    grpc::CallbackServerContext* context, const v1::GetModelRequest* request,
    v1::GetModelResponse* response) {
  return Run(
      "GetModel", context,
      [this, context, request, response](CallStats& stats) -> absl::Status {
        ASSIGN_OR_RETURN(const std::shared_ptr<const LoadedModel> m,
                         FindModel(*repository_, request->model()));
        FillInfo(*m, response->mutable_info());
        if (!request->omit_template()) {
          response->mutable_template_mesh()->set_draco(m->template_draco);
          stats.bytes_out += static_cast<int64_t>(m->template_draco.size());
        }
        return absl::OkStatus();
      });
}

#undef FACETUNE_MODEL_OR_RETURN

}  // namespace facetune::server
