#include "client/rpc_client.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/mesh_io.h"
#include "core/util/status_macros.h"

namespace facetune::client {

absl::Status FromGrpcStatus(const grpc::Status& status,
                            const std::string& what) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      absl::StrCat(what, ": ", status.error_message()));
}

bool IsRetryable(absl::StatusCode code) {
  return code == absl::StatusCode::kUnavailable ||
         code == absl::StatusCode::kResourceExhausted;
}

FaceTuneClient::FaceTuneClient(v1::FaceTune::StubInterface* stub,
                               ClientOptions options)
    : stub_(stub), options_(std::move(options)), rng_(std::random_device{}()) {}

double FaceTuneClient::BackoffSeconds(int retry_index) {
  const RetryOptions& r = options_.retry;
  const double base = std::min(
      r.max_backoff_seconds,
      r.initial_backoff_seconds * std::pow(r.backoff_multiplier, retry_index));
  const double jitter = std::clamp(r.jitter, 0.0, 1.0);
  absl::MutexLock lock(&mu_);
  std::uniform_real_distribution<double> factor(1.0 - jitter, 1.0);
  return std::max(0.0, base * factor(rng_));
}

absl::Status FaceTuneClient::Call(
    const std::string& what,
    absl::FunctionRef<grpc::Status(grpc::ClientContext*)> attempt) {
  for (int retry = 0;; ++retry) {
    grpc::ClientContext context;
    if (options_.deadline_seconds > 0) {
      context.set_deadline(
          std::chrono::system_clock::now() +
          std::chrono::duration_cast<std::chrono::system_clock::duration>(
              std::chrono::duration<double>(options_.deadline_seconds)));
    }
    if (!options_.token.empty()) {
      context.AddMetadata("authorization",
                          absl::StrCat("Bearer ", options_.token));
    }
    attempts_.fetch_add(1);
    absl::Status status = FromGrpcStatus(attempt(&context), what);
    if (status.ok() || !IsRetryable(status.code()) ||
        retry >= options_.retry.retries) {
      if (!status.ok() && retry > 0) {
        return absl::Status(
            status.code(), absl::StrCat(status.message(), " (after ", retry + 1,
                                        " attempts)"));
      }
      return status;
    }
    retries_.fetch_add(1);
    std::this_thread::sleep_for(
        std::chrono::duration<double>(BackoffSeconds(retry)));
  }
}

std::unique_ptr<grpc::ClientReaderWriterInterface<v1::RetargetRequest,
                                                  v1::RetargetResponse>>
FaceTuneClient::OpenRetarget(grpc::ClientContext* context) {
  if (!options_.token.empty()) {
    context->AddMetadata("authorization",
                         absl::StrCat("Bearer ", options_.token));
  }
  attempts_.fetch_add(1);
  return stub_->Retarget(context);
}

template <typename Request, typename Response>
absl::StatusOr<Response> FaceTuneClient::Unary(
    const std::string& what,
    grpc::Status (v1::FaceTune::StubInterface::*method)(grpc::ClientContext*,
                                                        const Request&,
                                                        Response*),
    const Request& request) {
  Response response;
  RETURN_IF_ERROR(Call(what, [&](grpc::ClientContext* context) {
    response.Clear();
    return (stub_->*method)(context, request, &response);
  }));
  return response;
}

absl::StatusOr<v1::EncodeResponse> FaceTuneClient::Encode(
    const v1::EncodeRequest& request) {
  return Unary("Encode", &v1::FaceTune::StubInterface::Encode, request);
}
absl::StatusOr<v1::DecodeResponse> FaceTuneClient::Decode(
    const v1::DecodeRequest& request) {
  return Unary("Decode", &v1::FaceTune::StubInterface::Decode, request);
}
absl::StatusOr<v1::TransferResponse> FaceTuneClient::Transfer(
    const v1::TransferRequest& request) {
  return Unary("Transfer", &v1::FaceTune::StubInterface::Transfer, request);
}
absl::StatusOr<v1::NeutralizeResponse> FaceTuneClient::Neutralize(
    const v1::NeutralizeRequest& request) {
  return Unary("Neutralize", &v1::FaceTune::StubInterface::Neutralize, request);
}
absl::StatusOr<v1::InterpolateResponse> FaceTuneClient::Interpolate(
    const v1::InterpolateRequest& request) {
  return Unary("Interpolate", &v1::FaceTune::StubInterface::Interpolate,
               request);
}
absl::StatusOr<v1::GenerateRigResponse> FaceTuneClient::GenerateRig(
    const v1::GenerateRigRequest& request) {
  return Unary("GenerateRig", &v1::FaceTune::StubInterface::GenerateRig,
               request);
}
absl::StatusOr<v1::GetModelResponse> FaceTuneClient::GetModel(
    const v1::GetModelRequest& request) {
  return Unary("GetModel", &v1::FaceTune::StubInterface::GetModel, request);
}

absl::StatusOr<v1::RegisterResponse> FaceTuneClient::Register(
    const v1::RegisterRequest& request) {
  return Unary("Register", &v1::FaceTune::StubInterface::Register, request);
}

absl::StatusOr<v1::ListModelsResponse> FaceTuneClient::ListModels() {
  return Unary("ListModels", &v1::FaceTune::StubInterface::ListModels,
               v1::ListModelsRequest());
}

absl::StatusOr<Mesh> DecodeTemplate(const v1::GetModelResponse& response) {
  const v1::ModelRef& ref = response.info().model();
  const std::string what = absl::StrCat("template of model '", ref.name(),
                                        "' version ", ref.version(), ": ");
  DracoDecodeOptions decode;
  decode.validate.reject_degenerate_faces = false;
  absl::StatusOr<Mesh> mesh =
      DecodeDraco(response.template_mesh().draco(), decode);
  if (!mesh.ok()) {
    return absl::Status(mesh.status().code(),
                        absl::StrCat(what, mesh.status().message()));
  }
  if (mesh->num_vertices() != response.info().vertex_count() ||
      mesh->num_faces() == 0) {
    return absl::InternalError(
        absl::StrCat(what, mesh->num_vertices(), " vertices and ",
                     mesh->num_faces(), " triangles, ModelInfo says ",
                     response.info().vertex_count(), " vertices"));
  }
  return mesh;
}

absl::StatusOr<std::shared_ptr<const ModelTemplate>> FaceTuneClient::Template(
    const v1::ModelRef& model) {
  v1::ModelRef ref = model;
  if (ref.version() == 0) {
    v1::GetModelRequest info_request;
    *info_request.mutable_model() = ref;
    info_request.set_omit_template(true);
    ASSIGN_OR_RETURN(const v1::GetModelResponse info, GetModel(info_request));
    ref = info.info().model();
  }
  const auto key = std::make_pair(ref.name(), ref.version());
  {
    absl::MutexLock lock(&mu_);
    if (auto it = templates_.find(key); it != templates_.end()) {
      return it->second;
    }
  }
  v1::GetModelRequest request;
  *request.mutable_model() = ref;
  ASSIGN_OR_RETURN(v1::GetModelResponse response, GetModel(request));
  ASSIGN_OR_RETURN(Mesh mesh, DecodeTemplate(response));
  auto t = std::make_shared<ModelTemplate>();
  t->info = std::move(*response.mutable_info());
  t->mesh = std::move(mesh);
  absl::MutexLock lock(&mu_);
  return templates_.emplace(key, std::move(t)).first->second;
}

namespace {

// The positions of an STL mesh in the template's vertex order, matching
// triangle k of `stl` to triangle k of `topology` corner by corner.
absl::StatusOr<Positions> RestoreStlVertexOrder(const std::string& path,
                                                const Mesh& stl,
                                                const Mesh& topology) {
  const std::string why =
      " (STL keeps no vertex order; facetune restores it from the triangle "
      "list, which must be the template's, in order)";
  if (stl.num_faces() != topology.num_faces()) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ": ", stl.num_faces(), " triangles, the template has ",
        topology.num_faces(), why));
  }
  std::vector<int32_t> source(topology.num_vertices(), -1);
  for (int64_t k = 0; k < topology.num_faces(); ++k) {
    for (int j = 0; j < 3; ++j) {
      const int32_t t = topology.triangles(k, j);
      const int32_t s = stl.triangles(k, j);
      if (source[t] == -1) {
        source[t] = s;
      } else if (source[t] != s) {
        return absl::InvalidArgumentError(absl::StrCat(
            path, ": triangle ", k, " does not match the template's", why));
      }
    }
  }
  Positions out(topology.num_vertices(), 3);
  for (int64_t t = 0; t < topology.num_vertices(); ++t) {
    if (source[t] < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ": template vertex ", t,
                       " is in no triangle, so an STL file cannot carry it"));
    }
    out.row(t) = stl.positions.row(source[t]);
  }
  return out;
}

}  // namespace

absl::StatusOr<std::string> FaceTuneClient::ReadWireMesh(
    const std::string& path, const v1::ModelRef& model, Triangles* triangles) {
  ReadMeshOptions read;
  read.validate.reject_degenerate_faces = false;
  read.validate.require_faces = false;  // only positions travel
  ASSIGN_OR_RETURN(Mesh mesh, ReadMesh(path, read));
  if (auto format = MeshFormatFromPath(path);
      format.ok() && *format == MeshFormat::kStl) {
    ASSIGN_OR_RETURN(const std::shared_ptr<const ModelTemplate> t,
                     Template(model));
    ASSIGN_OR_RETURN(mesh.positions,
                     RestoreStlVertexOrder(path, mesh, t->mesh));
    mesh.triangles = t->mesh.triangles;
  }
  if (triangles != nullptr) *triangles = std::move(mesh.triangles);
  mesh.triangles.resize(0, 3);
  DracoEncodeOptions encode;
  encode.method = DracoMethod::kPositionsOnly;
  encode.position_bits = options_.input_position_bits;
  encode.entropy_coding = options_.compact_inputs;
  auto bytes = EncodeDraco(mesh, encode);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(),
                        absl::StrCat(path, ": ", bytes.status().message()));
  }
  return bytes;
}

absl::StatusOr<Mesh> FaceTuneClient::DecodeWireMesh(
    const v1::Mesh& mesh, const v1::ModelRef& model, const std::string& what,
    const Triangles& triangles) {
  ASSIGN_OR_RETURN(const std::shared_ptr<const ModelTemplate> t,
                   Template(model));
  DracoDecodeOptions decode;
  decode.validate.reject_degenerate_faces = false;
  auto decoded = DecodeDracoWithTopology(mesh.draco(), t->mesh, decode);
  if (!decoded.ok()) {
    return absl::Status(decoded.status().code(),
                        absl::StrCat("response mesh for ", what, ": ",
                                     decoded.status().message()));
  }
  if (triangles.rows() > 0) decoded->triangles = triangles;
  return decoded;
}

absl::Status FaceTuneClient::WriteWireMesh(const v1::Mesh& mesh,
                                           const v1::ModelRef& model,
                                           const std::string& path,
                                           const Triangles& triangles) {
  ASSIGN_OR_RETURN(const Mesh m, DecodeWireMesh(mesh, model, path, triangles));
  return WriteMesh(path, m);
}

}  // namespace facetune::client
