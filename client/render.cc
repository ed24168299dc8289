#include "client/render.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/mesh/mesh.h"
#include "core/mesh/mesh_io.h"
#include "core/render/colormap.h"
#include "core/render/contact_sheet.h"
#include "core/render/png.h"
#include "core/render/rasterizer.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

absl::StatusOr<Mesh> Read(const std::string& path) {
  ReadMeshOptions read;
  read.validate.reject_degenerate_faces = false;
  absl::StatusOr<Mesh> mesh = ReadMesh(path, read);
  if (!mesh.ok() && !absl::StrContains(mesh.status().message(), path)) {
    return absl::Status(mesh.status().code(),
                        absl::StrCat(path, ": ", mesh.status().message()));
  }
  return mesh;
}

Eigen::AlignedBox3f Bounds(const Positions& p) {
  Eigen::AlignedBox3f box;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const Eigen::Vector3f v = p.row(i).transpose();
    if (v.allFinite()) box.extend(v);
  }
  return box;
}

}  // namespace

absl::StatusOr<Image> RenderMeshFiles(const RenderCommand& c) {
  if (c.inputs.empty()) return absl::InvalidArgumentError("render: no inputs");
  if (!absl::EndsWith(absl::AsciiStrToLower(c.output), ".png")) {
    return absl::InvalidArgumentError(absl::StrCat(
        "render: the output must be a .png file, got \"", c.output, "\""));
  }
  if (!c.labels.empty() && c.labels.size() != c.inputs.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "render: %d labels for %d inputs", c.labels.size(), c.inputs.size()));
  }
  if (c.tile < 16 || c.tile > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("render: tile size ", c.tile, " is outside [16, 4096]"));
  }
  if (!std::isfinite(c.max_mm) || c.max_mm <= 0) {
    return absl::InvalidArgumentError("render: --max-mm must be > 0");
  }

  std::vector<Mesh> meshes;
  meshes.reserve(c.inputs.size());
  Eigen::AlignedBox3f all;
  for (const std::string& path : c.inputs) {
    ASSIGN_OR_RETURN(Mesh mesh, Read(path));
    all.extend(Bounds(mesh.positions));
    meshes.push_back(std::move(mesh));
  }
  std::optional<Mesh> reference;
  if (!c.reference.empty()) {
    ASSIGN_OR_RETURN(reference, Read(c.reference));
    for (size_t i = 0; i < meshes.size(); ++i) {
      if (meshes[i].num_vertices() != reference->num_vertices()) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "render: %s has %d vertices, the reference %s has %d", c.inputs[i],
            meshes[i].num_vertices(), c.reference, reference->num_vertices()));
      }
    }
  }

  RenderOptions options;
  options.width = c.tile;
  options.height = c.tile;
  options.yaw_deg = c.yaw_deg;
  options.pitch_deg = c.pitch_deg;
  if (c.shared_framing && !all.isEmpty()) options.framing = all;

  std::vector<Image> tiles;
  std::vector<std::string> labels;
  for (size_t i = 0; i < meshes.size(); ++i) {
    std::vector<Eigen::Vector3f> colors;
    if (reference) {
      std::vector<float> mm(meshes[i].num_vertices());
      for (Eigen::Index v = 0; v < meshes[i].positions.rows(); ++v) {
        mm[v] =
            (meshes[i].positions.row(v) - reference->positions.row(v)).norm();
      }
      colors = ErrorColors(mm, c.max_mm);
    }
    absl::StatusOr<Image> tile =
        RenderMeshChecked(meshes[i], reference ? &colors : nullptr, options);
    if (!tile.ok()) {
      return absl::Status(
          tile.status().code(),
          absl::StrCat(c.inputs[i], ": ", tile.status().message()));
    }
    tiles.push_back(*std::move(tile));
    labels.push_back(c.labels.empty()
                         ? std::filesystem::path(c.inputs[i]).stem().string()
                         : c.labels[i]);
  }
  Image sheet = ContactSheet(tiles, labels, c.columns);
  if (reference) sheet = WithColorBar(sheet, c.max_mm);
  return sheet;
}

absl::Status RunRender(const RenderCommand& c, std::ostream& out) {
  ASSIGN_OR_RETURN(const Image sheet, RenderMeshFiles(c));
  RETURN_IF_ERROR(WritePng(c.output, sheet));
  if (c.verbose) {
    out << c.output << ": " << c.inputs.size() << " mesh"
        << (c.inputs.size() == 1 ? "" : "es") << ", " << sheet.width << " x "
        << sheet.height << " pixels"
        << (c.reference.empty()
                ? std::string()
                : absl::StrFormat(", coloured by distance to %s (0-%g mm)",
                                  c.reference, c.max_mm))
        << "\n";
  }
  return absl::OkStatus();
}

}  // namespace facetune
