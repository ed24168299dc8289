// Lossless compression for files facetune writes (model bundles, format
// version 3: docs/bundle-format.md): xz (LZMA2, liblzma) and byte planes,
// a reordering that puts byte k of every fixed-width element together so
// that the slowly varying bytes of numbers (a float's sign and exponent)
// form runs a compressor finds. Both are exact inverses of their pair.
//
// Thread-safety: reentrant.
#ifndef FACETUNE_CORE_UTIL_COMPRESSION_H_
#define FACETUNE_CORE_UTIL_COMPRESSION_H_

#include <cstddef>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace facetune {

// One .xz stream of `data` at `preset` (0-9; 6: xz's default, a 8 MiB
// dictionary, ~9 MiB to decode). Internal if liblzma fails.
absl::StatusOr<std::string> XzCompress(std::string_view data, int preset = 6);

// The bytes of one .xz stream. DataLoss for a corrupt or truncated stream,
// trailing bytes or a result longer than `max_bytes` (a bound a reader
// sets so that a hostile file cannot exhaust memory).
absl::StatusOr<std::string> XzDecompress(std::string_view xz, size_t max_bytes);

// `data` seen as elements of `width` bytes ([n, width] row-major), written
// column by column: byte 0 of every element, then byte 1, ... A tail of
// fewer than `width` bytes stays at the end as it was. width >= 1.
std::string SplitBytePlanes(std::string_view data, int width);
// The inverse of SplitBytePlanes with the same width.
std::string JoinBytePlanes(std::string_view planes, int width);

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_COMPRESSION_H_
