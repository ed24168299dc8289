// libFuzzer target over DecodeDraco + validation.
//
// The first input byte picks a mode:
//   even: the bytes as they arrive on the wire (the trailer, if any, checked);
//   odd:  the rest sealed with a valid facetune trailer, so that the fuzzer
//         gets past the checksum into the header bounds and Draco itself, as
//         an attacker who computes the CRC would.
// Every input must return (ok or an error status): a crash, a leak, a timeout
// (-timeout=) or an allocation over -rss_limit_mb is a finding.
#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/mesh/draco_codec.h"
#include "core/mesh/validate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    const uint32_t flags = 1, payload = static_cast<uint32_t>(bytes.size());
    bytes.append("FTD1");
    bytes.append(reinterpret_cast<const char*>(&flags), 4);
    bytes.append(reinterpret_cast<const char*>(&payload), 4);
    const uint32_t crc = static_cast<uint32_t>(
        crc32(0, reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
    bytes.append(reinterpret_cast<const char*>(&crc), 4);
  }
  facetune::DracoDecodeOptions options;
  options.max_vertices = 1 << 20;
  auto mesh = facetune::DecodeDraco(bytes, options);
  facetune::ValidateOptions validate = options.validate;
  validate.require_faces = false;  // point clouds decode without faces
  if (mesh.ok() && !facetune::ValidateMesh(*mesh, validate).ok()) {
    std::abort();  // DecodeDraco must only return validated meshes.
  }
  return 0;
}
