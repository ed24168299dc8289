// Blendshape rigs as binary glTF 2.0 (.glb), the form avatar platforms load
// (three.js, Babylon.js, Unity, Blender): one mesh whose base is the rig's
// neutral face and one morph target per shape.
//
// What a file holds (docs/gltf-rigs.md):
//   - one scene, one node, one mesh, one triangle primitive: POSITION and
//     NORMAL of the base face, indices (uint16 when V <= 65,535, else
//     uint32); positions in metres, as glTF defines them (rigs are in mm);
//   - one morph target per shape, in order: POSITION deltas and, with
//     `normals`, NORMAL deltas (each shape's vertex normals minus the
//     base's); the names in mesh.extras.targetNames (what three.js reads into
//     morphTargetDictionary), the default weights in mesh.weights (all 0);
//   - a target's deltas are a sparse accessor (indices and values of the
//     vertices it moves, zeros elsewhere) when that is smaller than the dense
//     array; deltas shorter than `zero_below_mm` count as zero;
//   - with `quantize`, KHR_mesh_quantization (listed as required): positions
//     and position deltas are normalized int16 in the node's frame, whose
//     translation and uniform scale map them back to metres (the step is the
//     face's largest half-extent / 32,767: ~3 um for a head), normals and
//     normal deltas normalized int16;
//   - with `corner_uvs`, TEXCOORD_0, the vertices split at UV seams;
//   - with `meshopt`, EXT_meshopt_compression (listed as required).
#ifndef FACETUNE_CORE_MESH_GLTF_RIG_H_
#define FACETUNE_CORE_MESH_GLTF_RIG_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/mesh/uv_seams.h"

namespace facetune {

// A morph-target weight animation of the rig's node (glTF animation
// channel path "weights", LINEAR): at times[f] seconds the targets' weights
// are weights[f * targets .. f * targets + targets - 1], in target order.
struct GlbWeightAnimation {
  std::string name = "performance";
  std::vector<float> times;    // [frames] seconds, >= 0, strictly increasing
  std::vector<float> weights;  // [frames * targets], finite
};

struct GlbRigOptions {
  // NORMAL on the base and normal deltas on every target.
  bool normals = true;
  // Sparse accessors for targets where they are smaller.
  bool sparse = true;
  // KHR_mesh_quantization (see above).
  bool quantize = false;
  // EXT_meshopt_compression (core/mesh/gltf_meshopt.h; listed as required):
  // every view compressed, losslessly, by meshoptimizer's codecs. Targets
  // are then written dense: the codec compresses their zeros better than
  // sparse accessors do, and cannot take their uint16 index views.
  bool meshopt = false;
  // Position deltas shorter than this are written as 0 (mm; 0: none). The
  // largest position error it adds is this.
  float zero_below_mm = 0.001f;
  // Normal deltas shorter than this are written as 0 (unit normals).
  float zero_normal_below = 1e-3f;
  std::string mesh_name = "face";
  // Shape names a rig convention has and this rig lacks, written as
  // mesh.extras.omittedTargetNames (e.g. ARKit's tongueOut for ICT's rigs).
  std::vector<std::string> omitted_names;
  // An animation of the targets' weights; empty times: none.
  GlbWeightAnimation animation;
  // The base's texture coordinates per triangle corner ([3F, 2], OBJ's
  // convention; empty: none): written as TEXCOORD_0 (v flipped to glTF's),
  // vertices split where their corners' UVs differ (the copies share the
  // vertex's position, normal and deltas; core/mesh/uv_seams.h).
  CornerUvs corner_uvs;
};

// The .glb of `base` (positions in mm and triangles; its vertex normals are
// computed) with one morph target per shape. InvalidArgument for: no
// vertices or no triangles, a triangle index out of range, a shape whose
// vertex count differs from the base's, a non-finite position, an empty or
// repeated name, a negative or non-finite threshold, an animation whose
// times do not increase or whose weights are not frames x targets finite
// values, corner UVs that are not one finite UV per corner.
absl::StatusOr<std::string> EncodeRigGlb(const Mesh& base,
                                         const std::vector<RigShape>& shapes,
                                         const GlbRigOptions& options = {});

// A rig read back from a .glb in the layout EncodeRigGlb writes (one mesh,
// one triangle primitive, POSITION morph targets), sparse, quantized and
// meshopt-compressed data resolved and the node's transform applied.
struct DecodedRig {
  Mesh base;               // positions in mm
  Positions base_normals;  // [V, 3]; empty without NORMAL
  // [V, 2] TEXCOORD_0 in OBJ's convention (v up); empty without it.
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uvs;
  std::vector<RigShape> shapes;  // base + each target's deltas, mm
  std::vector<std::string> omitted_names;
  std::vector<std::string> extensions_required;
};

// InvalidArgument with the reason for bytes that are not such a file (not a
// .glb, a broken accessor, missing target names, ...).
absl::StatusOr<DecodedRig> DecodeRigGlb(std::string_view glb);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_GLTF_RIG_H_
