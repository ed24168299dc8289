#include "core/util/crc32.h"

#include <zlib.h>

#include <algorithm>
#include <limits>

namespace facetune {

uint32_t Crc32(const char* data, size_t size, uint32_t crc) {
  uLong c = crc;
  while (size > 0) {  // zlib takes uInt lengths
    const uInt chunk = static_cast<uInt>(
        std::min<size_t>(size, std::numeric_limits<uInt>::max()));
    c = crc32(c, reinterpret_cast<const Bytef*>(data), chunk);
    data += chunk;
    size -= chunk;
  }
  return static_cast<uint32_t>(c);
}

}  // namespace facetune
