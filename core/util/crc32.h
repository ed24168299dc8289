// CRC-32 (zlib's, the PNG/gzip polynomial) over any number of bytes; the
// integrity check of facetune's file formats (Draco trailer, topology blobs,
// model bundles).
#ifndef FACETUNE_CORE_UTIL_CRC32_H_
#define FACETUNE_CORE_UTIL_CRC32_H_

#include <cstddef>
#include <cstdint>

namespace facetune {

// CRC of `size` bytes at `data`, continuing from `crc` (0 to start).
uint32_t Crc32(const char* data, size_t size, uint32_t crc = 0);

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_CRC32_H_
