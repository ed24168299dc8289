// Byte serialization of a MeshHierarchy and of Spirals, for model bundles.
//
// Format (version 1), every integer and float little-endian:
//   magic     8 bytes   "FTHIER\0\1" (hierarchy) or "FTSPIR\0\1" (spirals)
//   version   uint32    1
//   reserved  uint32    0
//   size      uint64    payload bytes
//   payload   `size` bytes (below)
//   crc32     uint32    zlib CRC-32 of every byte before it
// Hierarchy payload: int32 factor, uint32 level count, the input mesh, then
// per level: mesh, uint64 n + n int32 kept indices, uint64 m + m int32 face
// origins, down op, up op.
//   mesh: uint64 V, uint64 F, V*3 float32 positions, F*3 int32 triangles.
//   op:   int64 out, int64 in, uint64 nnz, nnz int64 rows, nnz int64 cols,
//         nnz float32 values.
// Spirals payload: int32 length, int32 dilation, uint64 V, uint64 L, V*L
// int32 indices (row-major).
//
// Loading checks sizes before allocating, the CRC, then structure (indices in
// range, operator shapes matching the level sizes), so corrupt or truncated
// bytes give an error status, never a crash: DataLoss for truncation and CRC
// mismatch, InvalidArgument for a wrong magic, an unknown version or an
// inconsistent structure. Saving then loading gives an equal value
// (HierarchiesEqual / SpiralsEqual).
//
// Thread-safety: free functions over values.
#ifndef FACETUNE_CORE_TOPOLOGY_SERIALIZE_H_
#define FACETUNE_CORE_TOPOLOGY_SERIALIZE_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"

namespace facetune {

inline constexpr uint32_t kTopologyFormatVersion = 1;

std::string SerializeHierarchy(const MeshHierarchy& hierarchy);
absl::StatusOr<MeshHierarchy> DeserializeHierarchy(absl::string_view bytes);

std::string SerializeSpirals(const Spirals& spirals);
absl::StatusOr<Spirals> DeserializeSpirals(absl::string_view bytes);

}  // namespace facetune

#endif  // FACETUNE_CORE_TOPOLOGY_SERIALIZE_H_
