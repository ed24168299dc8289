#include "core/mesh/draco_codec.h"

#include <algorithm>
#include <cstring>
#include <memory>
#include <new>
#include <numeric>
#include <optional>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_header.h"
#include "core/mesh/draco_positions.h"
#include "core/util/crc32.h"
#include "core/util/status_macros.h"
#include "draco/compression/decode.h"
#include "draco/compression/expert_encode.h"
#include "draco/mesh/mesh.h"
#include "draco/point_cloud/point_cloud.h"

namespace facetune {
namespace {

// Unique id of the attribute that carries each point's original vertex index.
constexpr uint32_t kVertexIndexAttributeId = 0x46540001;  // "FT" 1

absl::Status CheckEncodeOptions(const Mesh& mesh,
                                const DracoEncodeOptions& options) {
  if (options.position_bits < 0 || options.position_bits > 30) {
    return absl::InvalidArgumentError(absl::StrCat(
        "position_bits must be in [0, 30], got ", options.position_bits));
  }
  if (options.position_bits == 0 &&
      options.method == DracoMethod::kEdgebreaker) {
    return absl::InvalidArgumentError(
        "edgebreaker needs quantized positions (position_bits >= 1)");
  }
  if (options.speed < 0 || options.speed > 10) {
    return absl::InvalidArgumentError(
        absl::StrCat("speed must be in [0, 10], got ", options.speed));
  }
  ValidateOptions validate;
  validate.require_faces = options.method != DracoMethod::kPositionsOnly;
  validate.reject_degenerate_faces = false;
  if (mesh.num_vertices() == 0) {
    return absl::InvalidArgumentError("cannot encode a mesh with no vertices");
  }
  return ValidateMesh(mesh, validate);
}

// Edgebreaker drops unreferenced vertices and faces that repeat a vertex.
bool EdgebreakerIsExact(const Mesh& mesh) {
  std::vector<uint8_t> used(static_cast<size_t>(mesh.num_vertices()), 0);
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    const int32_t a = mesh.triangles(f, 0), b = mesh.triangles(f, 1),
                  c = mesh.triangles(f, 2);
    if (a == b || b == c || a == c) return false;
    used[a] = used[b] = used[c] = 1;
  }
  return std::all_of(used.begin(), used.end(), [](uint8_t u) { return u; });
}

int AddPositions(const Positions& positions, draco::PointCloud* pc) {
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32,
          false, sizeof(float) * 3, 0);
  const int id = pc->AddAttribute(ga, true, pc->num_points());
  pc->attribute(id)->buffer()->Write(0, positions.data(),
                                     sizeof(float) * positions.size());
  return id;
}

int AddVertexIndices(draco::PointCloud* pc) {
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_UINT32,
          false, sizeof(uint32_t), 0);
  const int id = pc->AddAttribute(ga, true, pc->num_points());
  std::vector<uint32_t> idx(pc->num_points());
  std::iota(idx.begin(), idx.end(), 0u);
  pc->attribute(id)->buffer()->Write(0, idx.data(),
                                     sizeof(uint32_t) * idx.size());
  pc->attribute(id)->set_unique_id(kVertexIndexAttributeId);
  return id;
}

void AppendTrailer(uint32_t flags, std::string* out) {
  const uint32_t payload = static_cast<uint32_t>(out->size());
  char trailer[kTrailerBytes];
  std::memcpy(trailer, kTrailerMagic, 4);
  std::memcpy(trailer + 4, &flags, 4);
  std::memcpy(trailer + 8, &payload, 4);
  const uint32_t crc32v = Crc32(trailer, 12, Crc32(out->data(), out->size()));
  std::memcpy(trailer + 12, &crc32v, 4);
  out->append(trailer, kTrailerBytes);
}

// The position attribute: 3 components of a numeric type. (Draco converts
// a bool attribute by loading its bytes as bool, undefined for any byte but
// 0 and 1.)
absl::StatusOr<const draco::PointAttribute*> PositionAttribute(
    const draco::PointCloud& pc) {
  const draco::PointAttribute* pos =
      pc.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (pos == nullptr || pos->num_components() != 3) {
    return absl::InvalidArgumentError(
        "Draco data has no 3-component position attribute");
  }
  if (pos->data_type() <= draco::DT_INVALID ||
      pos->data_type() >= draco::DT_BOOL) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco position attribute has data type ",
                     static_cast<int>(pos->data_type()),
                     "; positions must be integers or floats"));
  }
  return pos;
}

absl::StatusOr<Mesh> ConvertDecoded(const draco::PointCloud& pc,
                                    const draco::Mesh* mesh) {
  ASSIGN_OR_RETURN(const draco::PointAttribute* pos, PositionAttribute(pc));
  const draco::PointAttribute* index_att =
      pc.GetAttributeByUniqueId(kVertexIndexAttributeId);
  if (index_att != nullptr && (index_att->num_components() != 1 ||
                               index_att->data_type() != draco::DT_UINT32)) {
    index_att = nullptr;
  }
  const int64_t num_points = pc.num_points();
  std::vector<int32_t> point_to_vertex(static_cast<size_t>(num_points));
  int64_t num_vertices = num_points;
  if (index_att != nullptr) {
    int64_t max_index = -1;
    for (int64_t p = 0; p < num_points; ++p) {
      uint32_t v = 0;
      index_att->GetMappedValue(draco::PointIndex(static_cast<uint32_t>(p)),
                                &v);
      if (static_cast<int64_t>(v) >= num_points) {
        return absl::InvalidArgumentError(
            absl::StrCat("Draco vertex-index attribute holds ", v,
                         " for point ", p, ", out of range"));
      }
      point_to_vertex[p] = static_cast<int32_t>(v);
      max_index = std::max<int64_t>(max_index, v);
    }
    num_vertices = max_index + 1;
  } else {
    std::iota(point_to_vertex.begin(), point_to_vertex.end(), 0);
  }
  Mesh out;
  out.positions.resize(num_vertices, 3);
  std::vector<uint8_t> seen(static_cast<size_t>(num_vertices), 0);
  for (int64_t p = 0; p < num_points; ++p) {
    float xyz[3];
    if (!pos->ConvertValue<float, 3>(
            pos->mapped_index(draco::PointIndex(static_cast<uint32_t>(p))),
            xyz)) {
      return absl::InvalidArgumentError(
          absl::StrCat("cannot read position of point ", p));
    }
    const int32_t v = point_to_vertex[p];
    if (seen[v] &&
        (out.positions(v, 0) != xyz[0] || out.positions(v, 1) != xyz[1] ||
         out.positions(v, 2) != xyz[2])) {
      return absl::InvalidArgumentError(
          absl::StrCat("Draco points disagree on the position of vertex ", v));
    }
    seen[v] = 1;
    out.positions.row(v) << xyz[0], xyz[1], xyz[2];
  }
  if (std::find(seen.begin(), seen.end(), 0) != seen.end()) {
    return absl::InvalidArgumentError(
        "Draco vertex-index attribute leaves vertices without a position");
  }
  if (mesh != nullptr) {
    out.triangles.resize(mesh->num_faces(), 3);
    for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f) {
      const draco::Mesh::Face& face = mesh->face(f);
      for (int k = 0; k < 3; ++k) {
        const uint32_t p = face[k].value();
        if (p >= num_points) {
          return absl::InvalidArgumentError(
              absl::StrCat("Draco face ", f.value(), " references point ", p,
                           ", outside [0, ", num_points, ")"));
        }
        out.triangles(f.value(), k) = point_to_vertex[p];
      }
    }
    if (index_att != nullptr) CanonicalizeFaces(&out.triangles);
  }
  return out;
}

absl::StatusOr<Mesh> DecodeUnchecked(absl::string_view payload,
                                     const DracoHeaderInfo& info) {
  draco::DecoderBuffer buffer;
  buffer.Init(payload.data(), payload.size());
  draco::Decoder decoder;
  if (info.is_mesh) {
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "Draco could not decode the mesh: ", decoded.status().error_msg()));
    }
    const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
    return ConvertDecoded(*mesh, mesh.get());
  }
  auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco could not decode the point cloud: ",
                     decoded.status().error_msg()));
  }
  return ConvertDecoded(*decoded.value(), nullptr);
}

// `triangles` [F, 3] as the Draco mesh's faces.
void SetFaces(const Triangles& triangles, draco::Mesh* dm) {
  dm->SetNumFaces(static_cast<size_t>(triangles.rows()));
  for (int64_t f = 0; f < triangles.rows(); ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) {
      face[k] = draco::PointIndex(static_cast<uint32_t>(triangles(f, k)));
    }
    dm->SetFace(draco::FaceIndex(static_cast<uint32_t>(f)), face);
  }
}

}  // namespace

absl::StatusOr<std::string> EncodeDraco(const Mesh& mesh,
                                        const DracoEncodeOptions& options) {
  RETURN_IF_ERROR(CheckEncodeOptions(mesh, options));
  DracoMethod method = options.method;
  if (method == DracoMethod::kEdgebreaker && !EdgebreakerIsExact(mesh)) {
    method = DracoMethod::kSequential;
  }
  if (method == DracoMethod::kPositionsOnly &&
      (options.position_bits == 0 || !options.entropy_coding)) {
    // Draco's bytes without Draco's PointCloud (draco_positions.h): the
    // service's wire form, ~5x faster.
    std::string out =
        EncodeDracoPositions(mesh.positions, options.position_bits);
    if (options.checksum) AppendTrailer(kTrailerFlagPositionsOnly, &out);
    return out;
  }
  draco::EncoderBuffer buffer;
  draco::Status status;
  uint32_t flags = 0;
  // ExpertEncoder sets options per attribute: positions quantized, the vertex
  // index attribute delta-coded along the traversal (it is a smooth ramp on
  // scan-ordered meshes; parallelogram prediction costs twice the time).
  auto configure = [&](draco::ExpertEncoder* e, int pos_id, int index_id) {
    if (options.position_bits > 0) {
      e->SetAttributeQuantization(pos_id, options.position_bits);
    }
    e->SetSpeedOptions(options.speed, options.speed);
    if (!options.entropy_coding) {
      e->SetUseBuiltInAttributeCompression(false);
      // Nothing to gain from predicting fixed-width values: 2 bytes per
      // coordinate either way at 9-16 bits.
      (void)e->SetAttributePredictionScheme(pos_id, draco::PREDICTION_NONE);
    }
    if (index_id >= 0) {
      e->SetAttributePredictionScheme(index_id, draco::PREDICTION_DIFFERENCE);
    }
  };
  try {
    if (method == DracoMethod::kPositionsOnly) {
      draco::PointCloud pc;
      pc.set_num_points(static_cast<uint32_t>(mesh.num_vertices()));
      const int pos_id = AddPositions(mesh.positions, &pc);
      draco::ExpertEncoder encoder(pc);
      configure(&encoder, pos_id, -1);
      encoder.SetEncodingMethod(draco::POINT_CLOUD_SEQUENTIAL_ENCODING);
      status = encoder.EncodeToBuffer(&buffer);
      flags |= kTrailerFlagPositionsOnly;
    } else {
      draco::Mesh dm;
      dm.set_num_points(static_cast<uint32_t>(mesh.num_vertices()));
      const int pos_id = AddPositions(mesh.positions, &dm);
      int index_id = -1;
      if (method == DracoMethod::kEdgebreaker) {
        index_id = AddVertexIndices(&dm);
        flags |= kTrailerFlagVertexIndex;
      }
      SetFaces(mesh.triangles, &dm);
      draco::ExpertEncoder encoder(dm);
      configure(&encoder, pos_id, index_id);
      encoder.SetEncodingMethod(method == DracoMethod::kEdgebreaker
                                    ? draco::MESH_EDGEBREAKER_ENCODING
                                    : draco::MESH_SEQUENTIAL_ENCODING);
      status = encoder.EncodeToBuffer(&buffer);
    }
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError("out of memory while encoding Draco");
  }
  if (!status.ok()) {
    return absl::InternalError(
        absl::StrCat("Draco encoding failed: ", status.error_msg()));
  }
  std::string out(buffer.data(), buffer.size());
  if (options.checksum) AppendTrailer(flags, &out);
  return out;
}

absl::StatusOr<Mesh> DecodeDraco(absl::string_view bytes,
                                 const DracoDecodeOptions& options) {
  if (static_cast<int64_t>(bytes.size()) > options.max_input_bytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco data is ", bytes.size(),
                     " bytes, over the limit of ", options.max_input_bytes));
  }
  ASSIGN_OR_RETURN(const DracoHeaderInfo info, InspectDraco(bytes));
  if (options.require_checksum && !info.has_trailer) {
    return absl::InvalidArgumentError(
        "Draco data has no facetune integrity trailer (required here)");
  }
  if (info.declared_vertices > options.max_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco header declares ", info.declared_vertices,
                     " vertices, over the limit of ", options.max_vertices));
  }
  if (info.declared_faces > options.max_faces) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco header declares ", info.declared_faces,
                     " faces, over the limit of ", options.max_faces));
  }
  // Edgebreaker declares its encoded vertices, which may exceed the vertex
  // count (split vertices); the other methods declare it exactly.
  const bool exact_count = !(info.is_mesh && info.method == 1);
  if (options.expected_vertices >= 0 && exact_count &&
      info.declared_vertices != options.expected_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco data holds ", info.declared_vertices,
                     " vertices, expected ", options.expected_vertices));
  }
  absl::StatusOr<Mesh> mesh;
  const absl::string_view payload = bytes.substr(0, info.payload_bytes);
  std::optional<Positions> fast;
  if (!info.is_mesh && info.method == 0 && !info.has_metadata) {
    fast = DecodeDracoPositions(payload, options.max_vertices);
  }
  if (fast.has_value()) {
    mesh = Mesh{};
    mesh->positions = std::move(*fast);
  } else {
    try {
      mesh = DecodeUnchecked(payload, info);
    } catch (const std::bad_alloc&) {
      return absl::ResourceExhaustedError("out of memory while decoding Draco");
    } catch (const std::exception& e) {
      return absl::InvalidArgumentError(
          absl::StrCat("Draco decoding failed: ", e.what()));
    }
  }
  if (!mesh.ok()) {
    if (!info.has_trailer) {
      return absl::InvalidArgumentError(absl::StrCat(
          mesh.status().message(),
          " (no facetune trailer: the data may be truncated or corrupt)"));
    }
    return mesh.status();
  }
  if (mesh->num_vertices() > options.max_vertices ||
      mesh->num_faces() > options.max_faces) {
    return absl::InvalidArgumentError(absl::StrCat(
        "decoded mesh has ", mesh->num_vertices(), " vertices and ",
        mesh->num_faces(), " faces, over the limits"));
  }
  if (options.expected_vertices >= 0 &&
      mesh->num_vertices() != options.expected_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("Draco data holds ", mesh->num_vertices(),
                     " vertices, expected ", options.expected_vertices));
  }
  ValidateOptions validate = options.validate;
  if (!info.is_mesh) validate.require_faces = false;
  RETURN_IF_ERROR(ValidateMesh(*mesh, validate));
  return mesh;
}

namespace {

// DecodeDraco, checked against `topology`: the decoded mesh keeps its own
// triangles (none for positions only).
absl::StatusOr<Mesh> DecodeAgainstTopology(absl::string_view bytes,
                                           const Mesh& topology,
                                           const DracoDecodeOptions& options) {
  DracoDecodeOptions opt = options;
  opt.expected_vertices = topology.num_vertices();
  opt.validate.require_faces = false;
  const std::string name =
      !options.topology_name.empty()
          ? options.topology_name
          : absl::StrCat("the template: ", topology.num_vertices(),
                         " vertices, ", topology.num_faces(), " triangles");
  absl::StatusOr<Mesh> mesh = DecodeDraco(bytes, opt);
  if (!mesh.ok()) {
    return absl::Status(mesh.status().code(),
                        absl::StrCat(mesh.status().message(),
                                     "; the input must be a mesh of ", name));
  }
  if (mesh->num_faces() > 0) {
    if (!SameTriangles(mesh->triangles, topology.triangles)) {
      return absl::InvalidArgumentError(
          absl::StrCat("wrong topology: the mesh has ", mesh->num_faces(),
                       " triangles that are not those of ", name));
    }
  }
  return mesh;
}

}  // namespace

absl::StatusOr<Mesh> DecodeDracoWithTopology(
    absl::string_view bytes, const Mesh& topology,
    const DracoDecodeOptions& options) {
  absl::StatusOr<Mesh> mesh = DecodeAgainstTopology(bytes, topology, options);
  if (mesh.ok()) mesh->triangles = topology.triangles;
  return mesh;
}

absl::StatusOr<Positions> DecodeDracoPositionsWithTopology(
    absl::string_view bytes, const Mesh& topology,
    const DracoDecodeOptions& options) {
  absl::StatusOr<Mesh> mesh = DecodeAgainstTopology(bytes, topology, options);
  if (!mesh.ok()) return mesh.status();
  return std::move(mesh->positions);
}

}  // namespace facetune
