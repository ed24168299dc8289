// A generated rig (one face per expression class) as the binary glTF an
// avatar platform loads: the server's GenerateRig glb output and the CLI's
// `facetune rig OUT.glb` both write it here (core/mesh/gltf_rig.h holds the
// file layout, docs/gltf-rigs.md the contract).
#ifndef FACETUNE_CORE_DATA_RIG_EXPORT_H_
#define FACETUNE_CORE_DATA_RIG_EXPORT_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/mesh/uv_seams.h"

namespace facetune {

// The targets' names: the model's class names as they are, or ARKit's 51
// for a model of ICT-FaceKit's 53 shapes (core/data/arkit_names.h).
enum class RigNames { kModel, kArkit };

// Weights over time to animate the rig with, by name: names[i] is one of
// the file's target names (or the same with a leading capital, as Live Link
// Face writes ARKit's); targets that no name drives stay at 0.
struct RigAnimation {
  std::vector<std::string> names;
  std::vector<float> times;                 // [frames] seconds, increasing
  std::vector<std::vector<float>> weights;  // [frames][names]
};

struct RigExportOptions {
  RigNames names = RigNames::kModel;
  // Empty times: no animation.
  RigAnimation animation;
  // KHR_mesh_quantization: int16 positions and deltas, within 0.005 mm of
  // float32 for a head, ~30% smaller. false: float32.
  bool quantize = true;
  // EXT_meshopt_compression (GlbRigOptions::meshopt): lossless, ~30%
  // smaller again; loaders need meshoptimizer's decoder.
  bool meshopt = false;
  // The triangles' corner UVs ([3F, 2], GlbRigOptions::corner_uvs; a user
  // head's): TEXCOORD_0, vertices split at seams. Empty: none.
  CornerUvs corner_uvs;
};

// The .glb of a rig: names[i] is the class of shapes[i] ([V, 3] float32 mm,
// `triangles` their topology). The "neutral" shape is the base (the rig's
// neutral reconstruction); every other shape becomes a morph target, in
// order. InvalidArgument without a "neutral" shape or for mismatched sizes;
// FailedPrecondition, listing the missing shapes, for RigNames::kArkit when
// the classes are not ICT's 53; InvalidArgument for an animation whose
// names drive no target or name none of them; EncodeRigGlb's errors
// otherwise.
absl::StatusOr<std::string> ExportRigGlb(const std::vector<std::string>& names,
                                         const std::vector<Positions>& shapes,
                                         const Triangles& triangles,
                                         const RigExportOptions& options = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_RIG_EXPORT_H_
