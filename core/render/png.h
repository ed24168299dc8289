// PNG encoding and decoding of 8-bit RGB images, through zlib.
//
// EncodePng writes one PNG: signature, IHDR (bit depth 8, colour type 2 =
// RGB, no interlace), a single IDAT (zlib stream of rows, each with filter
// type 0 = None) and IEND; chunk CRCs are zlib's crc32.
//
// DecodePng is deliberately minimal: it reads 8-bit RGB, non-interlaced PNGs
// (what EncodePng writes, and any such file whose rows use the five standard
// filters), and rejects everything else (palette, grey, alpha, 16-bit,
// interlaced, bad CRC, truncated or trailing data) with InvalidArgument and a
// message naming the problem. It is meant for tests and tooling, not as a
// general PNG reader. Ancillary chunks are skipped.
//
// Errors: InvalidArgument (invalid image or PNG), ResourceExhausted (image
// larger than the limits), filesystem errors from WriteFileAtomically.
// Thread-safety: reentrant.
#ifndef FACETUNE_CORE_RENDER_PNG_H_
#define FACETUNE_CORE_RENDER_PNG_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/render/image.h"

namespace facetune {

struct PngOptions {
  // zlib level, 0 (store) .. 9 (smallest); 6 is zlib's default.
  int compression_level = 6;
};

// Requires image.IsValid(), width and height in [1, 2^24).
absl::StatusOr<std::string> EncodePng(const Image& image,
                                      const PngOptions& options = {});

// Encodes and writes atomically (temporary file + rename) to `path`.
absl::Status WritePng(const std::string& path, const Image& image,
                      const PngOptions& options = {});

struct PngDecodeOptions {
  // Largest accepted width * height, in pixels (bounds the allocation).
  int64_t max_pixels = int64_t{1} << 26;
};

absl::StatusOr<Image> DecodePng(absl::string_view png,
                                const PngDecodeOptions& options = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_PNG_H_
