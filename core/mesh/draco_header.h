// Internal to core/mesh: the facetune trailer and bounded parsing of Draco
// headers (InspectDraco is declared in draco_codec.h).
#ifndef FACETUNE_CORE_MESH_DRACO_HEADER_H_
#define FACETUNE_CORE_MESH_DRACO_HEADER_H_

#include <cstdint>

namespace facetune {

// Trailer: magic[4] "FTD1", flags u32, payload_bytes u32, crc32 u32 over the
// payload and the first 12 trailer bytes. Little endian.
inline constexpr char kTrailerMagic[4] = {'F', 'T', 'D', '1'};
inline constexpr int kTrailerBytes = 16;
inline constexpr uint32_t kTrailerFlagVertexIndex = 1u << 0;
inline constexpr uint32_t kTrailerFlagPositionsOnly = 1u << 1;
inline constexpr uint32_t kTrailerKnownFlags =
    kTrailerFlagVertexIndex | kTrailerFlagPositionsOnly;

// Metadata nesting deeper than this is rejected (Draco recurses on it).
inline constexpr int kMaxMetadataDepth = 8;

}  // namespace facetune

#endif  // FACETUNE_CORE_MESH_DRACO_HEADER_H_
