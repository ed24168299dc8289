#include "core/util/compression.h"

#include <lzma.h>

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace facetune {

absl::StatusOr<std::string> XzCompress(std::string_view data, int preset) {
  std::string out(lzma_stream_buffer_bound(data.size()), '\0');
  size_t written = 0;
  const lzma_ret r = lzma_easy_buffer_encode(
      static_cast<uint32_t>(std::clamp(preset, 0, 9)), LZMA_CHECK_CRC64,
      nullptr, reinterpret_cast<const uint8_t*>(data.data()), data.size(),
      reinterpret_cast<uint8_t*>(out.data()), &written, out.size());
  if (r != LZMA_OK) {
    return absl::InternalError(absl::StrCat("xz compression failed (", r, ")"));
  }
  out.resize(written);
  return out;
}

absl::StatusOr<std::string> XzDecompress(std::string_view xz,
                                         size_t max_bytes) {
  lzma_stream s = LZMA_STREAM_INIT;
  if (lzma_stream_decoder(&s, UINT64_MAX, 0) != LZMA_OK) {
    return absl::InternalError("xz decoder could not start");
  }
  std::string out;
  s.next_in = reinterpret_cast<const uint8_t*>(xz.data());
  s.avail_in = xz.size();
  lzma_ret r = LZMA_OK;
  while (r == LZMA_OK) {
    if (out.size() > max_bytes) break;
    const size_t had = out.size();
    const size_t chunk = std::max<size_t>(1 << 20, had / 2);
    out.resize(had + chunk);
    s.next_out = reinterpret_cast<uint8_t*>(out.data() + had);
    s.avail_out = chunk;
    r = lzma_code(&s, LZMA_FINISH);
    out.resize(had + chunk - s.avail_out);
  }
  const size_t unread = s.avail_in;
  lzma_end(&s);
  if (out.size() > max_bytes) {
    return absl::DataLossError(absl::StrCat(
        "xz data decompresses to more than ", max_bytes, " bytes"));
  }
  if (r != LZMA_STREAM_END) {
    return absl::DataLossError(
        r == LZMA_BUF_ERROR
            ? std::string("truncated xz data")
            : absl::StrCat("corrupt xz data (liblzma error ", r, ")"));
  }
  if (unread != 0) {
    return absl::DataLossError(
        absl::StrCat(unread, " bytes after the end of the xz data"));
  }
  return out;
}

std::string SplitBytePlanes(std::string_view data, int width) {
  const size_t w = static_cast<size_t>(std::max(width, 1));
  const size_t n = data.size() / w;
  std::string out(data.size(), '\0');
  for (size_t k = 0; k < w; ++k) {
    for (size_t i = 0; i < n; ++i) out[k * n + i] = data[i * w + k];
  }
  std::copy(data.begin() + n * w, data.end(), out.begin() + n * w);
  return out;
}

std::string JoinBytePlanes(std::string_view planes, int width) {
  const size_t w = static_cast<size_t>(std::max(width, 1));
  const size_t n = planes.size() / w;
  std::string out(planes.size(), '\0');
  for (size_t k = 0; k < w; ++k) {
    for (size_t i = 0; i < n; ++i) out[i * w + k] = planes[k * n + i];
  }
  std::copy(planes.begin() + n * w, planes.end(), out.begin() + n * w);
  return out;
}

}  // namespace facetune
