#include "core/render/png.h"

#include <zlib.h>

#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

constexpr char kSignature[] = "\x89PNG\r\n\x1a\n";
constexpr size_t kSignatureSize = 8;
constexpr int64_t kMaxDimension = int64_t{1} << 24;

void AppendU32(uint32_t v, std::string* out) {
  const char bytes[4] = {static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                         static_cast<char>(v >> 8), static_cast<char>(v)};
  out->append(bytes, 4);
}

uint32_t ReadU32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
         (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

uint32_t ChunkCrc(absl::string_view type_and_data) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths; feed in pieces to stay within them.
  const auto* p = reinterpret_cast<const Bytef*>(type_and_data.data());
  size_t left = type_and_data.size();
  while (left > 0) {
    const uInt n = static_cast<uInt>(std::min<size_t>(left, 1u << 30));
    crc = crc32(crc, p, n);
    p += n;
    left -= n;
  }
  return static_cast<uint32_t>(crc);
}

void AppendChunk(const char type[4], absl::string_view data, std::string* out) {
  AppendU32(static_cast<uint32_t>(data.size()), out);
  const size_t start = out->size();
  out->append(type, 4);
  out->append(data.data(), data.size());
  AppendU32(ChunkCrc(absl::string_view(*out).substr(start)), out);
}

uint8_t Paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a);
  const int pb = std::abs(p - b);
  const int pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return static_cast<uint8_t>(a);
  if (pb <= pc) return static_cast<uint8_t>(b);
  return static_cast<uint8_t>(c);
}

// Undoes the per-row filters of `raw` ([H, 1 + 3W]) into image->rgb.
absl::Status Unfilter(const std::string& raw, Image* image) {
  const size_t stride = 3 * static_cast<size_t>(image->width);
  const std::vector<uint8_t> zero_row(stride, 0);
  for (int y = 0; y < image->height; ++y) {
    const auto* in =
        reinterpret_cast<const uint8_t*>(raw.data()) + y * (stride + 1);
    const int filter = in[0];
    ++in;
    uint8_t* out = &image->rgb[y * stride];
    const uint8_t* up = y > 0 ? out - stride : zero_row.data();
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= 3 ? out[i - 3] : 0;
      const int b = up[i];
      const int c = i >= 3 ? up[i - 3] : 0;
      int predictor = 0;
      switch (filter) {
        case 0:
          break;
        case 1:
          predictor = a;
          break;
        case 2:
          predictor = b;
          break;
        case 3:
          predictor = (a + b) / 2;
          break;
        case 4:
          predictor = Paeth(a, b, c);
          break;
        default:
          return absl::InvalidArgumentError(absl::StrCat(
              "PNG: row ", y, " has unknown filter type ", filter));
      }
      out[i] = static_cast<uint8_t>(in[i] + predictor);
    }
  }
  return absl::OkStatus();
}

// One chunk of a PNG stream, viewing the stream's bytes.
struct Chunk {
  absl::string_view type;  // 4 bytes
  absl::string_view body;
};

// The chunk at `*pos` of `png`, its length and CRC checked; advances `*pos`
// past it.
absl::StatusOr<Chunk> NextChunk(absl::string_view png, size_t* pos) {
  const auto* data = reinterpret_cast<const unsigned char*>(png.data());
  if (png.size() - *pos < 12) {
    return absl::InvalidArgumentError(
        absl::StrCat("PNG: truncated chunk header at byte ", *pos));
  }
  const uint32_t length = ReadU32(data + *pos);
  Chunk chunk;
  chunk.type = png.substr(*pos + 4, 4);
  if (length > png.size() - *pos - 12) {
    return absl::InvalidArgumentError(absl::StrCat(
        "PNG: chunk ", chunk.type, " of ", length, " bytes runs past the end"));
  }
  chunk.body = png.substr(*pos + 8, length);
  const uint32_t stored_crc = ReadU32(data + *pos + 8 + length);
  if (ChunkCrc(png.substr(*pos + 4, 4 + length)) != stored_crc) {
    return absl::InvalidArgumentError(
        absl::StrCat("PNG: CRC mismatch in chunk ", chunk.type));
  }
  *pos += 12 + length;
  return chunk;
}

// Checks a 13-byte IHDR body (size, max_pixels, 8-bit RGB, no interlace)
// and sets image->width and height.
absl::Status ReadIhdr(absl::string_view body, const PngDecodeOptions& options,
                      Image* image) {
  const auto* h = reinterpret_cast<const unsigned char*>(body.data());
  const int64_t w = ReadU32(h);
  const int64_t ht = ReadU32(h + 4);
  if (w < 1 || ht < 1 || w >= kMaxDimension || ht >= kMaxDimension) {
    return absl::InvalidArgumentError(
        absl::StrCat("PNG: size ", w, "x", ht, " out of range"));
  }
  if (w * ht > options.max_pixels) {
    return absl::ResourceExhaustedError(absl::StrCat(
        "PNG: ", w, "x", ht, " exceeds max_pixels ", options.max_pixels));
  }
  if (h[8] != 8 || h[9] != 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("PNG: only 8-bit RGB is supported (bit depth ", int{h[8]},
                     ", colour type ", int{h[9]}, ")"));
  }
  if (h[10] != 0 || h[11] != 0) {
    return absl::InvalidArgumentError("PNG: unknown compression/filter");
  }
  if (h[12] != 0) {
    return absl::InvalidArgumentError("PNG: interlaced images unsupported");
  }
  image->width = static_cast<int>(w);
  image->height = static_cast<int>(ht);
  return absl::OkStatus();
}

// Inflates the concatenated IDAT data, which must hold exactly the filtered
// rows of image->width x image->height, and unfilters them into image->rgb.
absl::Status InflateImageData(const std::string& idat, Image* image) {
  const size_t stride = 3 * static_cast<size_t>(image->width);
  const size_t expected = (stride + 1) * static_cast<size_t>(image->height);
  // One spare byte tells "exact" from "more data than the image holds".
  std::string raw(expected + 1, '\0');
  uLongf raw_size = raw.size();
  const int rc =
      uncompress(reinterpret_cast<Bytef*>(raw.data()), &raw_size,
                 reinterpret_cast<const Bytef*>(idat.data()), idat.size());
  if (rc != Z_OK || raw_size != expected) {
    return absl::InvalidArgumentError(
        absl::StrCat("PNG: image data does not inflate to ", expected,
                     " bytes (zlib ", rc, ", got ", raw_size, ")"));
  }
  image->rgb.assign(expected - image->height, 0);
  return Unfilter(raw, image);
}

}  // namespace

absl::StatusOr<std::string> EncodePng(const Image& image,
                                      const PngOptions& options) {
  if (!image.IsValid()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "EncodePng: buffer of ", image.rgb.size(), " bytes does not match ",
        image.width, "x", image.height, " RGB"));
  }
  if (image.width < 1 || image.height < 1 || image.width >= kMaxDimension ||
      image.height >= kMaxDimension) {
    return absl::InvalidArgumentError(absl::StrCat(
        "EncodePng: size ", image.width, "x", image.height, " out of range"));
  }
  if (options.compression_level < 0 || options.compression_level > 9) {
    return absl::InvalidArgumentError(
        absl::StrCat("EncodePng: compression_level ", options.compression_level,
                     " not in [0, 9]"));
  }
  const size_t stride = 3 * static_cast<size_t>(image.width);
  std::string raw;
  raw.reserve((stride + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    raw.push_back('\0');  // filter type None
    raw.append(reinterpret_cast<const char*>(&image.rgb[y * stride]), stride);
  }
  uLongf compressed_size = compressBound(raw.size());
  std::string compressed(compressed_size, '\0');
  const int rc =
      compress2(reinterpret_cast<Bytef*>(compressed.data()), &compressed_size,
                reinterpret_cast<const Bytef*>(raw.data()), raw.size(),
                options.compression_level);
  if (rc != Z_OK) {
    return absl::InternalError(
        absl::StrCat("EncodePng: compress2 failed (", rc, ")"));
  }
  compressed.resize(compressed_size);

  std::string ihdr;
  AppendU32(static_cast<uint32_t>(image.width), &ihdr);
  AppendU32(static_cast<uint32_t>(image.height), &ihdr);
  ihdr.append("\x08\x02\x00\x00\x00", 5);  // depth 8, RGB, deflate, -, none

  std::string png(kSignature, kSignatureSize);
  AppendChunk("IHDR", ihdr, &png);
  AppendChunk("IDAT", compressed, &png);
  AppendChunk("IEND", "", &png);
  return png;
}

absl::Status WritePng(const std::string& path, const Image& image,
                      const PngOptions& options) {
  ASSIGN_OR_RETURN(const std::string png, EncodePng(image, options));
  return WriteFileAtomically(path, png);
}

absl::StatusOr<Image> DecodePng(absl::string_view png,
                                const PngDecodeOptions& options) {
  if (png.size() < kSignatureSize ||
      std::memcmp(png.data(), kSignature, kSignatureSize) != 0) {
    return absl::InvalidArgumentError("PNG: bad signature");
  }
  size_t pos = kSignatureSize;
  bool have_header = false;
  bool have_end = false;
  Image image;
  std::string idat;
  while (pos < png.size()) {
    ASSIGN_OR_RETURN(const Chunk chunk, NextChunk(png, &pos));
    const absl::string_view type = chunk.type;
    if (!have_header && type != "IHDR") {
      return absl::InvalidArgumentError("PNG: first chunk is not IHDR");
    }
    if (type == "IHDR") {
      if (have_header || chunk.body.size() != 13) {
        return absl::InvalidArgumentError("PNG: bad or repeated IHDR");
      }
      RETURN_IF_ERROR(ReadIhdr(chunk.body, options, &image));
      have_header = true;
    } else if (type == "IDAT") {
      idat.append(chunk.body.data(), chunk.body.size());
    } else if (type == "IEND") {
      have_end = true;
      break;
    } else if (type == "PLTE") {
      return absl::InvalidArgumentError("PNG: palette chunk unsupported");
    } else if ((type[0] & 0x20) == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("PNG: unknown critical chunk ", type));
    }
  }
  if (!have_end) return absl::InvalidArgumentError("PNG: missing IEND");
  if (pos != png.size()) {
    return absl::InvalidArgumentError("PNG: trailing bytes after IEND");
  }
  if (idat.empty()) return absl::InvalidArgumentError("PNG: no IDAT");
  RETURN_IF_ERROR(InflateImageData(idat, &image));
  return image;
}

}  // namespace facetune
