// EXT_meshopt_compression for the .glb files facetune writes (rigs,
// docs/gltf-rigs.md): every bufferView meshoptimizer's codecs take is
// stored compressed (lossless, but for the index codec's freedom to rotate a
// triangle's corners, winding kept), the file's uncompressed layout kept as a
// fallback buffer without data, and the extension listed as required.
// three.js (GLTFLoader with MeshoptDecoder), Babylon.js, Unity (glTFast)
// and gltfpack read it.
//
// tinygltf, which writes and reads the rest of the file, does not know the
// extension (nor a buffer without data), so both functions work on the
// .glb's JSON and binary chunks directly.
#ifndef FACETUNE_CORE_MESH_GLTF_MESHOPT_H_
#define FACETUNE_CORE_MESH_GLTF_MESHOPT_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace facetune {

// `glb` (one buffer, in its BIN chunk) with its bufferViews compressed:
// views of vertex data whose elements are a multiple of 4 bytes (at most
// 256) with meshoptimizer's vertex codec (mode ATTRIBUTES), triangle index
// views with its index codec (mode TRIANGLES); other views (none in a rig
// written without sparse accessors) are copied as they are.
// InvalidArgument for bytes that are not such a .glb.
absl::StatusOr<std::string> CompressGlbWithMeshopt(std::string_view glb);

// The inverse: a .glb whose compressed views are decoded back into one
// buffer and the extension dropped (what a reader without it can load).
// A file without the extension comes back unchanged. InvalidArgument for a
// broken file or compressed data that does not decode.
absl::StatusOr<std::string> DecompressGlbMeshopt(std::string_view glb);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_GLTF_MESHOPT_H_
