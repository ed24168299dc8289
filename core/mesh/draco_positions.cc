#include "core/mesh/draco_positions.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace facetune {
namespace {

// Everything up to the sequential decoder type: header, point count,
// attribute description.
constexpr unsigned char kHeader[] = {'D', 'R', 'A', 'C', 'O', 2, 3, 0, 0, 0, 0};
constexpr int kHeaderBytes = sizeof(kHeader);
constexpr unsigned char kAttribute[] = {1, 1, 0, 9, 3, 0, 0};
constexpr int kAttributeBytes = sizeof(kAttribute);
constexpr int kPrefixBytes = kHeaderBytes + 4 + kAttributeBytes;
constexpr unsigned char kQuantization = 2, kGeneric = 0;
constexpr signed char kPredictionNone = -2;

int MostSignificantBit(uint32_t v) {
  return v == 0 ? 0 : 31 - __builtin_clz(v);
}

}  // namespace

std::string EncodeDracoPositions(const Positions& positions, int bits) {
  const int64_t n = positions.rows();
  const float* p = positions.data();
  std::string out;
  out.reserve(static_cast<size_t>(kPrefixBytes + 4 + n * 12 + 17));
  out.append(reinterpret_cast<const char*>(kHeader), kHeaderBytes);
  const int32_t count = static_cast<int32_t>(n);
  out.append(reinterpret_cast<const char*>(&count), 4);
  out.append(reinterpret_cast<const char*>(kAttribute), kAttributeBytes);
  if (bits == 0) {
    out.push_back(static_cast<char>(kGeneric));
    out.append(reinterpret_cast<const char*>(p), sizeof(float) * 3 * n);
    return out;
  }
  // AttributeQuantizationTransform::ComputeParameters.
  float lo[3] = {p[0], p[1], p[2]}, hi[3] = {p[0], p[1], p[2]};
  for (int64_t i = 1; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      const float v = p[3 * i + c];
      if (lo[c] > v) lo[c] = v;
      if (hi[c] < v) hi[c] = v;
    }
  }
  float range = 0.f;
  for (int c = 0; c < 3; ++c) range = std::max(range, hi[c] - lo[c]);
  if (range == 0.f) range = 1.f;
  // Quantizer: inverse_delta = max / range; q = floor(v * inverse_delta + .5).
  const int32_t max_quantized = (int32_t{1} << bits) - 1;
  const float inverse_delta = static_cast<float>(max_quantized) / range;
  std::string symbols(static_cast<size_t>(n) * 3 * sizeof(uint32_t), '\0');
  uint32_t* s = reinterpret_cast<uint32_t*>(symbols.data());
  uint32_t all = 0;
  for (int64_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      // x >= min, so v + 0.5 > 0 and truncation is Draco's floor.
      const float v = (p[3 * i + c] - lo[c]) * inverse_delta;
      const int32_t q = static_cast<int32_t>(v + 0.5f);
      // ConvertSignedIntToSymbol of q >= 0.
      s[3 * i + c] = static_cast<uint32_t>(q) << 1;
      all |= s[3 * i + c];
    }
  }
  const int bytes = 1 + MostSignificantBit(all) / 8;
  out.push_back(static_cast<char>(kQuantization));
  out.push_back(static_cast<char>(kPredictionNone));
  out.push_back(0);  // not entropy coded
  out.push_back(static_cast<char>(bytes));
  const size_t at = out.size();
  out.resize(at + static_cast<size_t>(3 * n * bytes));
  char* dst = out.data() + at;
  if (bytes == 2) {
    for (int64_t i = 0; i < 3 * n; ++i) {
      const uint16_t v = static_cast<uint16_t>(s[i]);
      std::memcpy(dst + 2 * i, &v, 2);
    }
  } else {
    for (int64_t i = 0; i < 3 * n; ++i)
      std::memcpy(dst + bytes * i, &s[i], bytes);
  }
  out.append(reinterpret_cast<const char*>(lo), sizeof(lo));
  out.append(reinterpret_cast<const char*>(&range), sizeof(range));
  out.push_back(static_cast<char>(bits));
  return out;
}

std::optional<Positions> DecodeDracoPositions(absl::string_view payload,
                                              int64_t max_points) {
  const auto* b = reinterpret_cast<const unsigned char*>(payload.data());
  const size_t size = payload.size();
  if (size < kPrefixBytes + 1 || std::memcmp(b, kHeader, kHeaderBytes) != 0 ||
      std::memcmp(b + kHeaderBytes + 4, kAttribute, kAttributeBytes) != 0) {
    return std::nullopt;
  }
  int32_t count = 0;
  std::memcpy(&count, b + kHeaderBytes, 4);
  if (count < 1 || count > max_points) return std::nullopt;
  const int64_t values = int64_t{3} * count;
  const unsigned char* q = b + kPrefixBytes;
  const size_t left = size - kPrefixBytes;
  Positions out(count, 3);
  float* dst = out.data();
  if (q[0] == kGeneric) {
    if (left != 1 + static_cast<size_t>(values) * 4) return std::nullopt;
    std::memcpy(dst, q + 1, static_cast<size_t>(values) * 4);
    return out;
  }
  if (q[0] != kQuantization || left < 4 ||
      static_cast<signed char>(q[1]) != kPredictionNone || q[2] != 0) {
    return std::nullopt;
  }
  const int bytes = q[3];
  if (bytes < 1 || bytes > 4 ||
      left != 4 + static_cast<size_t>(values) * bytes + 17) {
    return std::nullopt;
  }
  const unsigned char* v = q + 4;
  const unsigned char* params = v + values * bytes;
  float lo[3], range;
  std::memcpy(lo, params, sizeof(lo));
  std::memcpy(&range, params + 12, sizeof(range));
  const int bits = params[16];
  if (bits < 1 || bits > 30 || !std::isfinite(range) || !std::isfinite(lo[0]) ||
      !std::isfinite(lo[1]) || !std::isfinite(lo[2])) {
    return std::nullopt;
  }
  // Dequantizer: delta = range / max; x = q * delta + min.
  const float delta = range / static_cast<float>((uint32_t{1} << bits) - 1);
  // ConvertSymbolToSignedInt, then dequantized.
  auto value = [&](uint32_t sym, int c) {
    const int32_t q = (sym & 1) ? -static_cast<int32_t>(sym >> 1) - 1
                                : static_cast<int32_t>(sym >> 1);
    return static_cast<float>(q) * delta + lo[c];
  };
  if (bytes == 2) {  // 9..16 bits: the wire form's
    for (int64_t i = 0; i < count; ++i) {
      for (int c = 0; c < 3; ++c) {
        uint16_t s16;
        std::memcpy(&s16, v + 2 * (3 * i + c), 2);
        dst[3 * i + c] = value(s16, c);
      }
    }
  } else {
    for (int64_t i = 0; i < count; ++i) {
      for (int c = 0; c < 3; ++c) {
        uint32_t sym = 0;
        std::memcpy(&sym, v + bytes * (3 * i + c), bytes);
        dst[3 * i + c] = value(sym, c);
      }
    }
  }
  return out;
}

}  // namespace facetune
