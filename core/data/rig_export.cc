#include "core/data/rig_export.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "core/data/arkit_names.h"
#include "core/mesh/gltf_rig.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::StatusOr<std::string> ExportRigGlb(const std::vector<std::string>& names,
                                         const std::vector<Positions>& shapes,
                                         const Triangles& triangles,
                                         const RigExportOptions& options) {
  if (names.size() != shapes.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "a rig of ", shapes.size(), " shapes with ", names.size(), " names"));
  }
  Mesh base;
  std::vector<RigShape> targets;
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == "neutral") {
      base = Mesh{shapes[i], triangles};
    } else {
      targets.push_back({names[i], shapes[i]});
    }
  }
  if (base.num_vertices() == 0) {
    return absl::InvalidArgumentError(
        "a .glb rig needs the \"neutral\" shape as its base");
  }
  GlbRigOptions glb;
  glb.quantize = options.quantize;
  if (options.names == RigNames::kArkit) {
    auto arkit = IctRigToArkit(base.positions, targets);
    if (!arkit.ok()) {
      return absl::FailedPreconditionError(
          absl::StrCat("ARKit names need a model of ICT-FaceKit's 53 shapes: ",
                       arkit.status().message()));
    }
    targets = *std::move(arkit);
    glb.omitted_names = ArkitNamesWithoutIctShape();
  }
  return EncodeRigGlb(base, targets, glb);
}

}  // namespace facetune
