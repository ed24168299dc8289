#include "server/wire.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune::server {
namespace {

constexpr int kDefaultPositionBits = 15;
constexpr char kUnits[] = "mm";

}  // namespace

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}


// "the template of model 'ict' version 3: 6706 vertices, 13380 triangles"
std::string TopologyName(const LoadedModel& m) {
  const Mesh& t = m.model->template_mesh();
  return absl::StrCat("the template of model '", m.name, "' version ",
                      m.version, ": ", t.num_vertices(), " vertices, ",
                      t.num_faces(), " triangles");
}

// Any failure to decode is the client's: INVALID_ARGUMENT (a checksum
// mismatch, DataLoss in the codec, included), naming the field and topology.
absl::StatusOr<Positions> DecodeMesh(const LoadedModel& m, const v1::Mesh& mesh,
                                     absl::string_view field, int64_t max_bytes,
                                     CallStats& stats) {
  if (mesh.draco().empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ": empty Draco bytes; expected a mesh of ", TopologyName(m)));
  }
  DracoDecodeOptions o;
  o.max_input_bytes = max_bytes;
  o.expected_vertices = m.model->template_mesh().num_vertices();
  stats.bytes_in += static_cast<int64_t>(mesh.draco().size());
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<Positions> decoded = DecodeDracoPositionsWithTopology(
      mesh.draco(), m.model->template_mesh(), o);
  stats.metrics->CodecTime(CodecOp::kDecode, SecondsSince(start));
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", decoded.status().message(), " (expected ",
                     TopologyName(m), ")"));
  }
  const Positions& p = *decoded;
  for (int64_t i = 0; i < p.size(); ++i) {
    if (!std::isfinite(p.data()[i])) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": vertex ", i / 3, " has a non-finite coordinate (",
          TopologyName(m), ", finite positions in mm)"));
    }
  }
  return *std::move(decoded);
}

absl::StatusOr<std::vector<Positions>> DecodeMeshes(
    const LoadedModel& m,
    const google::protobuf::RepeatedPtrField<v1::Mesh>& meshes,
    absl::string_view field, int64_t max_bytes, CallStats& stats) {
  if (meshes.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": at least one mesh is required"));
  }
  std::vector<Positions> out;
  out.reserve(meshes.size());
  for (int i = 0; i < meshes.size(); ++i) {
    ASSIGN_OR_RETURN(Positions p,
                     DecodeMesh(m, meshes[i], absl::StrCat(field, "[", i, "]"),
                                max_bytes, stats));
    out.push_back(std::move(p));
  }
  return out;
}

absl::StatusOr<std::vector<float>> CheckedCode(
    const google::protobuf::RepeatedField<float>& values, int64_t dim,
    absl::string_view field, const LoadedModel& m) {
  if (values.size() != dim) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": expected ", dim, " floats (model '", m.name,
                     "' version ", m.version, "), got ", values.size()));
  }
  for (int i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat(field, "[", i, "] is not finite"));
    }
  }
  return std::vector<float>(values.begin(), values.end());
}

absl::StatusOr<FaceCodes> CheckedCodes(const v1::Codes& codes,
                                       absl::string_view field,
                                       const LoadedModel& m) {
  FaceCodes out;
  ASSIGN_OR_RETURN(out.content,
                   CheckedCode(codes.content(), m.model->content_dim(),
                               absl::StrCat(field, ".content"), m));
  ASSIGN_OR_RETURN(out.style, CheckedCode(codes.style(), m.model->style_dim(),
                                          absl::StrCat(field, ".style"), m));
  return out;
}

// Validated output options, before any heavy work.
absl::StatusOr<DracoEncodeOptions> OutputEncoding(const v1::OutputOptions& o) {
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

absl::Status EncodeMeshes(const LoadedModel& m,
                          const std::vector<Positions>& faces,
                          const DracoEncodeOptions& e,
                          google::protobuf::RepeatedPtrField<v1::Mesh>* out,
                          CallStats& stats) {
  Mesh mesh;
  if (e.method != DracoMethod::kPositionsOnly) {
    mesh.triangles = m.model->template_mesh().triangles;
  }
  for (const Positions& p : faces) {
    mesh.positions = p;
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<std::string> bytes = EncodeDraco(mesh, e);
    stats.metrics->CodecTime(CodecOp::kEncode, SecondsSince(start));
    if (!bytes.ok()) {
      return absl::InternalError(
          absl::StrCat("encoding an output mesh: ", bytes.status().message()));
    }
    stats.bytes_out += static_cast<int64_t>(bytes->size());
    *out->Add()->mutable_draco() = *std::move(bytes);
  }
  return absl::OkStatus();
}

absl::StatusOr<float> Alpha(bool set, float alpha) {
  if (!set) return 1.0f;
  if (!std::isfinite(alpha)) {
    return absl::InvalidArgumentError("alpha must be finite");
  }
  return alpha;
}

// The neutral reference; not decoded (ignored) when alpha == 1.
absl::StatusOr<NeutralSource> Neutral(const LoadedModel& m,
                                      const v1::NeutralStyle& n, float alpha,
                                      int64_t max_bytes, CallStats& stats) {
  if (alpha == 1.0f) return NeutralSource{NeutralFromClass{}};
  switch (n.source_case()) {
    case v1::NeutralStyle::kFace: {
      ASSIGN_OR_RETURN(Positions p, DecodeMesh(m, n.face(), "neutral.face",
                                               max_bytes, stats));
      return NeutralSource{StyleFromMesh{std::move(p)}};
    }
    case v1::NeutralStyle::kCode: {
      ASSIGN_OR_RETURN(std::vector<float> c,
                       CheckedCode(n.code().values(), m.model->style_dim(),
                                   "neutral.code.values", m));
      return NeutralSource{StyleFromCode{std::move(c)}};
    }
    default:
      return NeutralSource{NeutralFromClass{}};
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
}

}  // namespace facetune::server
