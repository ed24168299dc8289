// Internal to core/mesh: the service's wire form written and read without
// building Draco's PointCloud, for the two layouts of positions only that
// need no entropy coder.
//
// Both are what Draco 1.5.5's encoder writes for a point cloud with one
// float32 position attribute (identity mapping) under
// POINT_CLOUD_SEQUENTIAL_ENCODING, bitstream 2.3, no metadata:
//   header   "DRACO" 2 3, encoder type 0 (point cloud), method 0, flags u16 0
//   i32      number of points N
//   u8 1     attribute encoders;  varint 1 attribute: type 0 (POSITION),
//            data type 9 (FLOAT32), 3 components, normalized 0, varint id 0
//   u8       sequential decoder: 2 = quantization, 0 = generic (raw)
//   quantization (bits in [1, 30]):
//     i8 -2 (no prediction), u8 0 (not entropy coded), u8 B bytes per value,
//     3N values, each the zigzag symbol (q << 1) of q = floor((x - min_c) *
//     (2^bits - 1) / range + 0.5), B = 1 + msb(OR of all symbols) / 8, little
//     endian; then f32 min[3], f32 range (largest extent, 1 when all equal),
//     u8 bits
//   generic (bits 0): 3N float32, the positions as they are
// The encoder is checked byte for byte against Draco's, and the decoder
// against Draco's decoding of the same bytes (tests/core/mesh).
#ifndef FACETUNE_CORE_MESH_DRACO_POSITIONS_H_
#define FACETUNE_CORE_MESH_DRACO_POSITIONS_H_

#include <optional>
#include <string>

#include "absl/strings/string_view.h"
#include "core/mesh/mesh.h"

namespace facetune {

// The Draco bitstream above for `positions` ([N, 3] float32, N >= 1, finite:
// the caller validates) at `bits` in [0, 30] (0: raw float32).
std::string EncodeDracoPositions(const Positions& positions, int bits);

// Positions ([N, 3] float32) when `payload` (a Draco bitstream without the
// facetune trailer) is exactly one of the layouts above, with N <=
// max_points; nullopt for anything else, which the caller hands to Draco.
// Never reads outside `payload`.
std::optional<Positions> DecodeDracoPositions(absl::string_view payload,
                                              int64_t max_points);

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_DRACO_POSITIONS_H_
