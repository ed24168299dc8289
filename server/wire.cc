#include "server/wire.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/limits.h"
#include "core/util/status_macros.h"

namespace facetune::server {

absl::StatusOr<std::shared_ptr<const LoadedModel>> FindModel(
    const ModelRepository& repository, const v1::ModelRef& ref) {
  if (!ref.name().empty() && repository.size() == 0) {
    return absl::UnavailableError(
        "no model is loaded yet: the server is not ready; retry, preferably "
        "on another replica");
  }
  return repository.Get(ref.name(), ref.version());
}

absl::StatusOr<Positions> DecodeMesh(const LoadedModel& m, const v1::Mesh& mesh,
                                     absl::string_view field,
                                     CallContext& call) {
  if (mesh.draco().empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": empty Draco bytes; expected a mesh of ",
                     m.model->topology_name()));
  }
  DracoDecodeOptions o;
  o.max_input_bytes = call.max_mesh_bytes;
  o.validate.require_finite = false;
  o.topology_name = m.model->topology_name();
  call.bytes_in += static_cast<int64_t>(mesh.draco().size());
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<Positions> decoded = DecodeDracoPositionsWithTopology(
      mesh.draco(), m.model->template_mesh(), o);
  call.telemetry->CodecTime(CodecOp::kDecode, SecondsSince(start));
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", decoded.status().message()));
  }
  return decoded;
}

namespace {

constexpr char kUnits[] = "mm";

// Every mesh, named field[i] (an empty list is FaceModel's to reject).
absl::StatusOr<std::vector<Positions>> DecodeMeshes(
    const LoadedModel& m,
    const google::protobuf::RepeatedPtrField<v1::Mesh>& meshes,
    absl::string_view field, CallContext& call) {
  std::vector<Positions> out;
  out.reserve(meshes.size());
  for (int i = 0; i < meshes.size(); ++i) {
    ASSIGN_OR_RETURN(
        Positions p,
        DecodeMesh(m, meshes[i], absl::StrCat(field, "[", i, "]"), call));
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<float> CopyCode(const google::protobuf::RepeatedField<float>& v) {
  return std::vector<float>(v.begin(), v.end());
}

FaceCodes CopyCodes(const v1::Codes& codes) {
  return FaceCodes{CopyCode(codes.content()), CopyCode(codes.style())};
}

absl::StatusOr<StyleSource> ParseStyle(const LoadedModel& m, const v1::Style& s,
                                       CallContext& call) {
  switch (s.source_case()) {
    case v1::Style::kMesh: {
      ASSIGN_OR_RETURN(Positions p,
                       DecodeMesh(m, s.mesh(), "style.mesh", call));
      return StyleFromMesh{std::move(p)};
    }
    case v1::Style::kCode:
      return StyleFromCode{CopyCode(s.code().values())};
    case v1::Style::kExpression:
      return StyleFromClass{s.expression()};
    case v1::Style::kChange: {
      StyleFromChange change;
      ASSIGN_OR_RETURN(change.face, DecodeMesh(m, s.change().face(),
                                               "style.change.face", call));
      ASSIGN_OR_RETURN(
          change.neutral,
          DecodeMesh(m, s.change().neutral(), "style.change.neutral", call));
      if (s.change().support_set_case() == v1::StyleChange::kSupportMm) {
        change.support_mm = s.change().support_mm();
      }
      return change;
    }
    default:
      return absl::InvalidArgumentError(
          "style is required: set style.mesh, style.code, style.expression "
          "or style.change");
  }
}

// The neutral reference; not decoded when `used` is false (when FaceModel
// ignores it: at alpha 1, or for a change of style).
absl::StatusOr<NeutralSource> ParseNeutral(const LoadedModel& m,
                                           const v1::NeutralStyle& n, bool used,
                                           CallContext& call) {
  if (!used) return NeutralSource{NeutralFromClass{}};
  switch (n.source_case()) {
    case v1::NeutralStyle::kFace: {
      ASSIGN_OR_RETURN(Positions p,
                       DecodeMesh(m, n.face(), "neutral.face", call));
      return NeutralSource{StyleFromMesh{std::move(p)}};
    }
    case v1::NeutralStyle::kCode:
      return NeutralSource{StyleFromCode{CopyCode(n.code().values())}};
    default:
      return NeutralSource{NeutralFromClass{}};
  }
}

absl::StatusOr<FaceSource> ParseEndpoint(const LoadedModel& m,
                                         const v1::Endpoint& e,
                                         absl::string_view field,
                                         CallContext& call) {
  switch (e.source_case()) {
    case v1::Endpoint::kMesh: {
      ASSIGN_OR_RETURN(
          Positions p,
          DecodeMesh(m, e.mesh(), absl::StrCat(field, ".mesh"), call));
      return FaceSource{std::move(p)};
    }
    case v1::Endpoint::kCodes:
      return FaceSource{CopyCodes(e.codes())};
    default:
      return absl::InvalidArgumentError(absl::StrCat(
          field, " is required: set ", field, ".mesh or ", field, ".codes"));
  }
}

absl::StatusOr<InterpolationSpace> ParseSpace(v1::InterpolationSpace space) {
  switch (space) {
    case v1::INTERPOLATION_SPACE_CONTENT:
      return InterpolationSpace::kContent;
    case v1::INTERPOLATION_SPACE_STYLE:
      return InterpolationSpace::kStyle;
    case v1::INTERPOLATION_SPACE_BOTH:
      return InterpolationSpace::kBoth;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("space must be INTERPOLATION_SPACE_CONTENT, _STYLE or "
                       "_BOTH, got ",
                       static_cast<int>(space)));
  }
}

}  // namespace

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

absl::StatusOr<EncodeRequest> ParseEncode(const LoadedModel& m,
                                          const v1::EncodeRequest& request,
                                          CallContext& call) {
  EncodeRequest r;
  ASSIGN_OR_RETURN(r.meshes, DecodeMeshes(m, request.meshes(), "meshes", call));
  return r;
}

DecodeRequest ParseDecode(const v1::DecodeRequest& request) {
  DecodeRequest r;
  r.codes.reserve(request.codes_size());
  for (const v1::Codes& c : request.codes()) r.codes.push_back(CopyCodes(c));
  return r;
}

absl::StatusOr<TransferRequest> ParseTransfer(
    const LoadedModel& m, const v1::TransferRequest& request,
    CallContext& call) {
  TransferRequest r;
  if (request.alpha_set_case() == v1::TransferRequest::kAlpha) {
    r.alpha = request.alpha();
  }
  ASSIGN_OR_RETURN(r.contents,
                   DecodeMeshes(m, request.contents(), "contents", call));
  ASSIGN_OR_RETURN(r.style, ParseStyle(m, request.style(), call));
  ASSIGN_OR_RETURN(r.neutral,
                   ParseNeutral(m, request.neutral(), UsesNeutral(r), call));
  return r;
}

absl::StatusOr<NeutralizeRequest> ParseNeutralize(
    const LoadedModel& m, const v1::NeutralizeRequest& request,
    CallContext& call) {
  NeutralizeRequest r;
  ASSIGN_OR_RETURN(r.meshes, DecodeMeshes(m, request.meshes(), "meshes", call));
  ASSIGN_OR_RETURN(r.neutral,
                   ParseNeutral(m, request.neutral(), /*used=*/true, call));
  return r;
}

absl::StatusOr<InterpolateRequest> ParseInterpolate(
    const LoadedModel& m, const v1::InterpolateRequest& request,
    CallContext& call) {
  InterpolateRequest r;
  ASSIGN_OR_RETURN(r.space, ParseSpace(request.space()));
  r.t.assign(request.t().begin(), request.t().end());
  ASSIGN_OR_RETURN(r.start, ParseEndpoint(m, request.start(), "start", call));
  ASSIGN_OR_RETURN(r.end, ParseEndpoint(m, request.end(), "end", call));
  return r;
}

absl::StatusOr<GenerateRigRequest> ParseGenerateRig(
    const LoadedModel& m, const v1::GenerateRigRequest& request,
    CallContext& call) {
  GenerateRigRequest r;
  if (request.alpha_set_case() == v1::GenerateRigRequest::kAlpha) {
    r.alpha = request.alpha();
  }
  if (request.has_face() == request.has_user_face()) {
    return absl::InvalidArgumentError(
        "one of face and user_face is required, not both");
  }
  // A user_face's registered face is the caller's to set.
  if (request.has_face()) {
    ASSIGN_OR_RETURN(r.face, DecodeMesh(m, request.face(), "face", call));
  }
  r.expressions.assign(request.expressions().begin(),
                       request.expressions().end());
  r.class_support = !request.ignore_class_support();
  // A .glb's base is the neutral shape.
  if (request.has_glb() && !r.expressions.empty() &&
      std::find(r.expressions.begin(), r.expressions.end(), "neutral") ==
          r.expressions.end()) {
    r.expressions.push_back("neutral");
  }
  ASSIGN_OR_RETURN(r.neutral,
                   ParseNeutral(m, request.neutral(), r.alpha != 1.0f, call));
  return r;
}

RigExportOptions ParseGlbOptions(const v1::GlbOptions& o) {
  RigExportOptions r;
  r.names = o.names() == v1::GlbOptions::NAMES_ARKIT ? RigNames::kArkit
                                                     : RigNames::kModel;
  r.quantize = !o.float_positions();
  r.meshopt = o.meshopt();
  return r;
}

// Validated output options, before any heavy work.
absl::StatusOr<DracoEncodeOptions> ParseOutputOptions(
    const v1::OutputOptions& o) {
  DracoEncodeOptions e;
  e.position_bits =
      o.position_bits_set_case() == v1::OutputOptions::kPositionBits
          ? o.position_bits()
          : kDefaultPositionBits;
  if (e.position_bits < 0 || e.position_bits > 30) {
    return absl::InvalidArgumentError(
        absl::StrCat("output.position_bits must be in 0..30 (0 = raw float32), "
                     "got ",
                     e.position_bits));
  }
  e.entropy_coding = o.compact();
  if (!o.full_mesh()) {
    e.method = DracoMethod::kPositionsOnly;
  } else {
    // Edgebreaker quantizes; raw float32 full meshes go sequential.
    e.method = e.position_bits == 0 ? DracoMethod::kSequential
                                    : DracoMethod::kEdgebreaker;
  }
  return e;
}

absl::Status EncodeMeshes(const Triangles& triangles,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallContext& call) {
  Mesh mesh;
  if (e.method != DracoMethod::kPositionsOnly) mesh.triangles = triangles;
  for (const Positions& p : faces) {
    mesh.positions = p;
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<std::string> bytes = EncodeDraco(mesh, e);
    call.telemetry->CodecTime(CodecOp::kEncode, SecondsSince(start));
    if (!bytes.ok()) {
      return absl::InternalError(
          absl::StrCat("encoding an output mesh: ", bytes.status().message()));
    }
    call.bytes_out += static_cast<int64_t>(bytes->size());
    *out->Add()->mutable_draco() = *std::move(bytes);
  }
  return absl::OkStatus();
}

absl::Status EncodeMeshes(const LoadedModel& m,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallContext& call) {
  return EncodeMeshes(m.model->template_mesh().triangles, faces, e, out, call);
}

void AppendCodes(const std::vector<FaceCodes>& codes,
                 google::protobuf::RepeatedPtrField<v1::Codes>* out) {
  for (const FaceCodes& f : codes) {
    v1::Codes* c = out->Add();
    c->mutable_content()->Add(f.content.begin(), f.content.end());
    c->mutable_style()->Add(f.style.begin(), f.style.end());
  }
}

void SetRef(const LoadedModel& m, v1::ModelRef* ref) {
  ref->set_name(m.name);
  ref->set_version(m.version);
}

void FillInfo(const LoadedModel& m, v1::ModelInfo* info) {
  SetRef(m, info->mutable_model());
  for (const std::string& e : m.model->expressions()) info->add_expressions(e);
  info->set_content_size(static_cast<int32_t>(m.model->content_dim()));
  info->set_style_size(static_cast<int32_t>(m.model->style_dim()));
  info->set_vertex_count(
      static_cast<int32_t>(m.model->template_mesh().num_vertices()));
  info->set_face_count(
      static_cast<int32_t>(m.model->template_mesh().num_faces()));
  info->set_units(kUnits);
  auto& md = *info->mutable_metadata();
  if (!m.training_config_json.empty()) {
    md["training_config"] = m.training_config_json;
  }
  if (!m.evaluation_json.empty()) md["evaluation"] = m.evaluation_json;
  md["load_seconds"] = absl::StrCat(m.load_seconds);
  // How Transfer, Neutralize and GenerateRig treat the input face
  // (FaceModel::residual): "residual" keeps it and adds the change.
  md["translation"] = m.model->residual() ? "residual" : "decode";
  if (m.model->has_class_support()) md["class_support"] = "GenerateRig";
}

void FillFailure(const ModelLoadFailure& f, v1::ModelLoadFailure* out) {
  out->mutable_model()->set_name(f.name);
  out->mutable_model()->set_version(f.version);
  out->set_error(f.status.ToString());
  out->set_serving_previous(f.serving_previous);
}

absl::Status CheckUserMeshCount(int count, absl::string_view field) {
  if (count > kMaxUserMeshes) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", count, " user meshes; at most ",
                     kMaxUserMeshes, " per call"));
  }
  return absl::OkStatus();
}

absl::StatusOr<int64_t> BatchFaces(const v1::EncodeRequest& r) {
  RETURN_IF_ERROR(CheckBatchSize("meshes", r.meshes_size(), "mesh"));
  return r.meshes_size();
}

absl::StatusOr<int64_t> BatchFaces(const v1::DecodeRequest& r) {
  RETURN_IF_ERROR(CheckBatchSize("codes", r.codes_size(), "code"));
  return r.codes_size();
}

absl::StatusOr<int64_t> BatchFaces(const v1::TransferRequest& r) {
  RETURN_IF_ERROR(CheckUserMeshCount(r.user_contents_size(), "user_contents"));
  RETURN_IF_ERROR(CheckBatchSize(
      "contents", r.contents_size() + r.user_contents_size(), "mesh"));
  return r.contents_size() + r.user_contents_size() +
         (r.style().has_change() ? 2 : 0);
}

absl::StatusOr<int64_t> BatchFaces(const v1::NeutralizeRequest& r) {
  RETURN_IF_ERROR(CheckUserMeshCount(r.user_meshes_size(), "user_meshes"));
  RETURN_IF_ERROR(
      CheckBatchSize("meshes", r.meshes_size() + r.user_meshes_size(), "mesh"));
  return r.meshes_size() + r.user_meshes_size();
}

absl::StatusOr<int64_t> BatchFaces(const v1::InterpolateRequest& r) {
  RETURN_IF_ERROR(CheckBatchSize("t", r.t_size(), "value"));
  return r.t_size() + 2;
}

absl::StatusOr<int64_t> BatchFaces(const LoadedModel& m,
                                   const v1::GenerateRigRequest& r) {
  // A .glb's base, "neutral", is generated whether listed or not
  // (ParseGenerateRig adds it); count it at most once more.
  const int64_t listed = r.expressions_size();
  const bool adds_neutral =
      r.has_glb() && listed > 0 &&
      std::find(r.expressions().begin(), r.expressions().end(), "neutral") ==
          r.expressions().end();
  RETURN_IF_ERROR(CheckRigShapes(static_cast<int>(listed + adds_neutral)));
  return listed > 0 ? listed + adds_neutral
                    : static_cast<int64_t>(m.model->expressions().size());
}

absl::Status ReserveWorkingMemory(const LoadedModel& m, int64_t faces,
                                  CallContext& call) {
  if (call.budget == nullptr) return absl::OkStatus();
  ASSIGN_OR_RETURN(call.working,
                   call.budget->Reserve(m.model->BatchWorkingBytes(faces),
                                        "the batch's working memory"));
  return absl::OkStatus();
}

}  // namespace facetune::server
