#include "core/data/rig_export.h"

#include <cctype>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/data/arkit_names.h"
#include "core/mesh/gltf_rig.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

// `a`'s weights in target order, as `out` (nothing for no frames).
absl::Status AnimateTargets(const RigAnimation& a,
                            const std::vector<RigShape>& targets,
                            GlbWeightAnimation* out) {
  if (a.times.empty()) return absl::OkStatus();
  if (a.weights.size() != a.times.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the animation has ", a.times.size(), " times and ",
                     a.weights.size(), " frames of weights"));
  }
  std::vector<int> column(targets.size(), -1);
  int driven = 0;
  for (size_t i = 0; i < a.names.size(); ++i) {
    std::string name = a.names[i];
    if (!name.empty()) name[0] = std::tolower(name[0]);
    for (size_t t = 0; t < targets.size(); ++t) {
      if (targets[t].name == a.names[i] || targets[t].name == name) {
        if (column[t] < 0) ++driven;
        column[t] = static_cast<int>(i);
      }
    }
  }
  if (driven == 0) {
    return absl::InvalidArgumentError(
        "the animation's names drive none of the rig's targets");
  }
  out->times = a.times;
  out->weights.reserve(a.times.size() * targets.size());
  for (size_t f = 0; f < a.weights.size(); ++f) {
    if (a.weights[f].size() != a.names.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("animation frame ", f, " has ", a.weights[f].size(),
                       " weights for ", a.names.size(), " names"));
    }
    for (size_t t = 0; t < targets.size(); ++t) {
      out->weights.push_back(column[t] < 0 ? 0.0f : a.weights[f][column[t]]);
    }
  }
  return absl::OkStatus();
}

}  // namespace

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
  glb.meshopt = options.meshopt;
  glb.corner_uvs = options.corner_uvs;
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
  RETURN_IF_ERROR(AnimateTargets(options.animation, targets, &glb.animation));
  return EncodeRigGlb(base, targets, glb);
}

}  // namespace facetune
