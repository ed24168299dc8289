// The Draco wire codec: a Mesh to compressed bytes and back, with the vertex
// order preserved exactly, and a hardened decoder for untrusted bytes.
//
// Wire layout (docs/wire-format.md): a standard Draco 2.2 bitstream followed by
// a 16-byte facetune trailer {"FTD1", flags u32, payload size u32, CRC-32 u32}
// (little endian). Standard Draco decoders stop at the end of the bitstream and
// ignore the trailer, so the bytes stay valid .drc files.
//
// Methods (measured in docs/wire-format.md):
//  - kEdgebreaker (default): Draco's edgebreaker connectivity coder with the
//    original vertex index as an extra integer attribute, so the decoder puts
//    every vertex back in its row. Edgebreaker re-orders faces; the decoder
//    returns them in canonical order (each triangle rotated to start at its
//    smallest index, orientation kept, then sorted), which is the original
//    order for every mesh written by facetune's readers whose face list is
//    canonical already, and the same triangles for every other. Meshes that
//    edgebreaker cannot carry exactly (unreferenced vertices, faces repeating a
//    vertex) are sent with kSequential automatically.
//  - kSequential: Draco's sequential coder; vertices and faces exactly as
//  given.
//  - kPositionsOnly: positions alone, as an order-preserving point cloud; for
//    a receiver that already knows the topology (a model's template). The
//    decoded Mesh has no faces; DecodeDracoWithTopology() restores them. This
//    is the service's wire form: 8.2x smaller than raw on the ICT face and
//    ~1.6 ms to encode+decode, where edgebreaker takes ~5.5 ms.
//
// Thread-safety: all functions are reentrant.
#ifndef FACETUNE_CORE_MESH_DRACO_CODEC_H_
#define FACETUNE_CORE_MESH_DRACO_CODEC_H_

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"
#include "core/mesh/validate.h"
#include "core/util/limits.h"

namespace facetune {

enum class DracoMethod { kEdgebreaker, kSequential, kPositionsOnly };

// The position quantization the server, the client and the files use unless
// told otherwise, bits per coordinate (~0.005 mm on a face; see
// DracoEncodeOptions::position_bits).
inline constexpr int kDefaultPositionBits = 15;

struct DracoEncodeOptions {
  DracoMethod method = DracoMethod::kEdgebreaker;
  // Position quantization, bits per coordinate over the bounding cube, in
  // [1, 30]. The error bound is sqrt(3)/2 * extent / (2^bits - 1): 15 bits
  // keeps the maximum error on the ICT face (198.8 mm extent) at 0.0050 mm
  // (14 bits: 0.0103 mm). 0 disables quantization (kSequential and
  // kPositionsOnly only: raw float32, lossless).
  int position_bits = kDefaultPositionBits;
  // Draco speed, 0 (smallest output) to 10 (fastest). Applies to encoding and
  // decoding; 7 picks parallelogram prediction and the standard traversal.
  int speed = 7;
  // Entropy-code the quantized values (Draco's built-in attribute
  // compression). false stores them as fixed-width integers instead, still a
  // standard Draco bitstream that any decoder reads: at 15 bits 2 bytes per
  // coordinate (40 KB for the 6,706-vertex ICT face instead of 29 KB) for a
  // fraction of the encode and decode time (docs/wire-format.md). Ignored
  // without quantization (raw float32 is never entropy-coded).
  bool entropy_coding = true;
  // Append the integrity trailer. Without it a decoder cannot tell a flipped
  // bit from a valid mesh.
  bool checksum = true;
};

// Limits that a decoder of untrusted bytes enforces before Draco allocates.
struct DracoDecodeOptions {
  int64_t max_input_bytes = kMaxMeshBytes;  // bytes
  int64_t max_vertices = int64_t{1} << 21;  // 2,097,152 vertices
  int64_t max_faces = int64_t{1} << 22;     // 4,194,304 triangles
  // When >= 0, the number of vertices the receiver expects (its template);
  // anything else is rejected from the header, before decoding.
  int64_t expected_vertices = -1;
  // Reject bytes without a facetune trailer. Off by default so that plain
  // .drc files from other tools can be read.
  bool require_checksum = false;
  // Applied to the decoded mesh (faces are not required for point clouds).
  ValidateOptions validate;
  // How the *WithTopology decoders name their topology in errors (empty:
  // "the template: V vertices, F triangles").
  std::string topology_name;
};

// Encodes `mesh`. InvalidArgument for an invalid mesh or options.
absl::StatusOr<std::string> EncodeDraco(const Mesh& mesh,
                                        const DracoEncodeOptions& options = {});

// Decodes bytes from EncodeDraco or any Draco 2.2 mesh / 2.3 point cloud.
// Never crashes on hostile input: every failure is InvalidArgument (malformed
// or over a limit) or DataLoss (checksum mismatch), with what was wrong.
absl::StatusOr<Mesh> DecodeDraco(absl::string_view bytes,
                                 const DracoDecodeOptions& options = {});

// What a Draco header declares, read without decoding the geometry.
struct DracoHeaderInfo {
  int version_major = 0;
  int version_minor = 0;
  bool is_mesh = false;  // false: point cloud
  int method = 0;        // Draco's: mesh 0 sequential / 1 edgebreaker
  bool has_metadata = false;
  int64_t declared_vertices = 0;  // points (sequential) or encoded vertices
  int64_t declared_faces = 0;     // 0 for point clouds
  bool has_trailer = false;       // facetune trailer present and intact
  uint32_t trailer_flags = 0;
  int64_t payload_bytes = 0;  // bytes of the Draco bitstream proper
};

// Decodes bytes that must carry a mesh of `topology`'s template: either
// positions only (kPositionsOnly, the service's wire form) or a full mesh
// whose triangles are the template's (in any order and rotation). Returns the
// positions with the template's triangles, in the template's order.
// InvalidArgument names the expected topology when the bytes do not match.
absl::StatusOr<Mesh> DecodeDracoWithTopology(
    absl::string_view bytes, const Mesh& topology,
    const DracoDecodeOptions& options = {});

// The same checks and errors, returning only the positions ([V, 3] float32,
// template order): what facetune-server decodes requests with, without
// copying the template's triangles into every mesh (160 KB for ICT).
absl::StatusOr<Positions> DecodeDracoPositionsWithTopology(
    absl::string_view bytes, const Mesh& topology,
    const DracoDecodeOptions& options = {});

// Parses the Draco header (and skips metadata with strict bounds) and the
// facetune trailer. InvalidArgument if malformed, DataLoss on a bad checksum.
absl::StatusOr<DracoHeaderInfo> InspectDraco(absl::string_view bytes);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_DRACO_CODEC_H_
