#include "core/mesh/validate.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace facetune {

absl::Status ValidateMesh(const Mesh& mesh, const ValidateOptions& options) {
  const int64_t num_v = mesh.num_vertices();
  if (options.require_faces && (num_v == 0 || mesh.num_faces() == 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh is empty: ", num_v, " vertices, ", mesh.num_faces(), " faces"));
  }
  for (int64_t v = 0; options.require_finite && v < num_v; ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.positions(v, k))) {
        return absl::InvalidArgumentError(
            absl::StrCat("vertex ", v, " has a non-finite coordinate (",
                         mesh.positions(v, 0), ", ", mesh.positions(v, 1), ", ",
                         mesh.positions(v, 2), ")"));
      }
    }
  }
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    const int32_t a = mesh.triangles(f, 0), b = mesh.triangles(f, 1),
                  c = mesh.triangles(f, 2);
    for (int32_t idx : {a, b, c}) {
      if (idx < 0 || idx >= num_v) {
        return absl::InvalidArgumentError(absl::StrCat(
            "face ", f, " (", a, ", ", b, ", ", c, ") references vertex ", idx,
            ", outside [0, ", num_v, ")"));
      }
    }
    if (options.reject_degenerate_faces && (a == b || b == c || a == c)) {
      return absl::InvalidArgumentError(
          absl::StrCat("face ", f, " (", a, ", ", b, ", ", c,
                       ") is degenerate: it repeats a vertex"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckSameTopology(const Mesh& mesh, const Mesh& reference) {
  if (mesh.num_vertices() != reference.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat("wrong topology: mesh has ", mesh.num_vertices(),
                     " vertices, the template has ", reference.num_vertices()));
  }
  if (mesh.num_faces() != reference.num_faces()) {
    return absl::InvalidArgumentError(
        absl::StrCat("wrong topology: mesh has ", mesh.num_faces(),
                     " triangles, the template has ", reference.num_faces()));
  }
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    if (mesh.triangles.row(f) != reference.triangles.row(f)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "wrong topology: face ", f, " is (", mesh.triangles(f, 0), ", ",
          mesh.triangles(f, 1), ", ", mesh.triangles(f, 2),
          "), the template has (", reference.triangles(f, 0), ", ",
          reference.triangles(f, 1), ", ", reference.triangles(f, 2), ")"));
    }
  }
  return absl::OkStatus();
}

}  // namespace facetune
