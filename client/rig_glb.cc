#include "client/rig_glb.h"

#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/data/arkit_names.h"
#include "core/mesh/gltf_rig.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::client {

bool IsGlbPath(const std::string& path) {
  return absl::EndsWith(absl::AsciiStrToLower(path), ".glb");
}

absl::Status WriteRigGlb(FaceTuneClient& client,
                         const v1::GenerateRigResponse& response,
                         const Triangles& triangles,
                         const RigCommand& command) {
  const std::string& path = command.output_dir;
  Mesh base;
  std::vector<RigShape> shapes;
  for (const v1::RigShape& s : response.shapes()) {
    const std::string what = absl::StrCat(path, " (", s.expression(), ")");
    ASSIGN_OR_RETURN(Mesh m, client.DecodeWireMesh(s.mesh(), response.model(),
                                                   what, triangles));
    if (s.expression() == "neutral") {
      base = std::move(m);
    } else {
      shapes.push_back({s.expression(), std::move(m.positions)});
    }
  }
  if (base.num_vertices() == 0) {
    return absl::FailedPreconditionError(
        "GenerateRig returned no \"neutral\" shape, the base of a .glb rig");
  }
  GlbRigOptions options;
  options.quantize = command.quantize;
  if (command.names == "arkit") {
    auto arkit = IctRigToArkit(base.positions, shapes);
    if (!arkit.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--names arkit needs a model of ICT-FaceKit's 53 "
                       "shapes: ",
                       arkit.status().message()));
    }
    shapes = *std::move(arkit);
    options.omitted_names = ArkitNamesWithoutIctShape();
  } else if (command.names != "model") {
    return absl::InvalidArgumentError(absl::StrCat(
        "names must be \"model\" or \"arkit\", not \"", command.names, "\""));
  }
  ASSIGN_OR_RETURN(const std::string glb, EncodeRigGlb(base, shapes, options));
  return WriteFileAtomically(path, glb);
}

absl::Status WriteTemplateGlb(const std::string& path,
                              const Mesh& template_mesh) {
  GlbRigOptions options;
  options.quantize = false;  // exact template positions, as float32 metres
  ASSIGN_OR_RETURN(const std::string glb,
                   EncodeRigGlb(template_mesh, {}, options));
  return WriteFileAtomically(path, glb);
}

}  // namespace facetune::client
