// Hostile Draco buffers: each must be rejected with an error status, quickly,
// without crashing. Run under the asan preset too.
#include <zlib.h>

#include <chrono>
#include <cstring>
#include <random>
#include <string>

#include "core/mesh/draco_codec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

// The trailer as docs/wire-format.md specifies it, written independently of
// the codec, so that a crafted payload carries a valid checksum.
std::string WithTrailer(std::string payload, uint32_t flags = 1) {
  const uint32_t size = static_cast<uint32_t>(payload.size());
  payload.append("FTD1");
  payload.append(reinterpret_cast<const char*>(&flags), 4);
  payload.append(reinterpret_cast<const char*>(&size), 4);
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(payload.data()), payload.size()));
  payload.append(reinterpret_cast<const char*>(&crc), 4);
  return payload;
}

std::string Varint(uint32_t v) {
  std::string s;
  while (v >= 0x80) {
    s.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  s.push_back(static_cast<char>(v));
  return s;
}

// "DRACO" 2.2, geometry type, method, flags.
std::string Header(uint8_t type, uint8_t method, uint16_t flags = 0) {
  std::string h = "DRACO";
  h.push_back(2);
  h.push_back(type == 0 ? 3 : 2);
  h.push_back(static_cast<char>(type));
  h.push_back(static_cast<char>(method));
  h.append(reinterpret_cast<const char*>(&flags), 2);
  return h;
}

class HostileTest : public ::testing::Test {
 protected:
  // Decodes `bytes`, expects an error, and tracks the slowest rejection.
  absl::Status ExpectRejected(const std::string& bytes,
                              const DracoDecodeOptions& opt = {}) {
    const auto start = std::chrono::steady_clock::now();
    auto m = DecodeDraco(bytes, opt);
    const double ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start)
                          .count();
    worst_ms_ = std::max(worst_ms_, ms);
    EXPECT_FALSE(m.ok()) << "hostile buffer of " << bytes.size()
                         << " bytes decoded";
    return m.status();
  }
  void TearDown() override {
    // A hang guard, not a performance test (bench/ measures the real time).
    EXPECT_LT(worst_ms_, 2000.0);
    std::cout << "slowest rejection: " << worst_ms_ << " ms\n";
  }
  double worst_ms_ = 0;
};

TEST_F(HostileTest, EmptyAndTiny) {
  EXPECT_THAT(ExpectRejected("").message(), HasSubstr("empty"));
  EXPECT_THAT(ExpectRejected("DRA").message(), HasSubstr("shorter"));
  EXPECT_THAT(ExpectRejected("NOTDRACO-DATA").message(),
              HasSubstr("not Draco data"));
  EXPECT_THAT(
      ExpectRejected(std::string("DRACO\x01\x01\x01\x01\0\0", 11)).message(),
      HasSubstr("unsupported Draco bitstream version 1.1"));
}

TEST_F(HostileTest, EveryTruncationIsRejected) {
  auto full = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(full.ok());
  // With the trailer gone the decoder has no checksum: Draco's own parser
  // meets the truncation.
  const std::string payload = full->substr(0, full->size() - 16);
  for (size_t len = 0; len < payload.size(); len += (len < 64 ? 1 : 211)) {
    (void)ExpectRejected(payload.substr(0, len));
    (void)ExpectRejected(
        full->substr(0, len + 16));  // truncated with trailer bytes
  }
}

TEST_F(HostileTest, EveryBitFlipIsCaughtByTheChecksum) {
  auto full = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(full.ok());
  std::mt19937 rng(42);
  for (int i = 0; i < 300; ++i) {
    std::string b = *full;
    const size_t pos = rng() % b.size();
    b[pos] = static_cast<char>(b[pos] ^ (1 << (rng() % 8)));
    const absl::Status s = ExpectRejected(b);
    EXPECT_TRUE(s.code() == absl::StatusCode::kDataLoss ||
                s.code() == absl::StatusCode::kInvalidArgument)
        << s;
  }
}

TEST_F(HostileTest, BitFlipsWithoutChecksumNeverCrash) {
  auto full = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(full.ok());
  const std::string payload = full->substr(0, full->size() - 16);
  std::mt19937 rng(7);
  int decoded = 0;
  for (int i = 0; i < 300; ++i) {
    std::string b = payload;
    for (int k = 0; k < 1 + static_cast<int>(rng() % 4); ++k) {
      const size_t pos = rng() % b.size();
      b[pos] = static_cast<char>(b[pos] ^ (1 << (rng() % 8)));
    }
    auto m = DecodeDraco(b);
    // Without a checksum a flip can land in a value and still decode; then
    // the result must be a valid mesh.
    if (m.ok()) {
      ++decoded;
      EXPECT_TRUE(ValidateMesh(*m).ok());
    }
  }
  std::cout << decoded << " of 300 unchecksummed flipped buffers decoded\n";
  // With require_checksum they are all refused.
  DracoDecodeOptions strict;
  strict.require_checksum = true;
  EXPECT_THAT(ExpectRejected(payload, strict).message(),
              HasSubstr("no facetune integrity trailer"));
}

TEST_F(HostileTest, RandomBuffers) {
  std::mt19937 rng(1234);
  for (int i = 0; i < 500; ++i) {
    std::string b(1 + rng() % 2000, '\0');
    for (char& c : b) c = static_cast<char>(rng());
    if (i % 2)
      b.replace(0, std::min<size_t>(11, b.size()), Header(1, i % 4 == 1));
    (void)ExpectRejected(b);
    (void)ExpectRejected(WithTrailer(b));
  }
}

TEST_F(HostileTest, MetadataCountsThatWouldLoopForSeconds) {
  // Draco 1.5.5 loops num_att_metadata times even after the buffer ends.
  std::string b =
      Header(1, 0, 0x8000) + Varint(0xffffffffu) + std::string(940, '\0');
  EXPECT_THAT(ExpectRejected(b).message(), HasSubstr("metadata"));
  EXPECT_THAT(ExpectRejected(WithTrailer(b)).message(), HasSubstr("metadata"));
  // An entry that claims 4 GB of value bytes.
  b = Header(1, 0, 0x8000) + Varint(0) + Varint(1) +
      "\x01"
      "a" +
      Varint(0xfffffff0u) + "xyz";
  EXPECT_THAT(ExpectRejected(WithTrailer(b)).message(), HasSubstr("metadata"));
  // Nesting deeper than the limit.
  b = Header(1, 0, 0x8000) + Varint(0);
  for (int i = 0; i < 64; ++i)
    b += Varint(0) + Varint(1) +
         "\x01"
         "s";
  b += Varint(0) + Varint(0) + std::string(32, '\0');
  EXPECT_THAT(ExpectRejected(WithTrailer(b)).message(), HasSubstr("metadata"));
}

TEST_F(HostileTest, DeclaredCountsOverTheLimits) {
  // Sequential mesh declaring 2^31 points and few faces.
  std::string b =
      Header(1, 0) + Varint(1) + Varint(0x7fffffffu) + std::string(64, '\0');
  EXPECT_THAT(ExpectRejected(WithTrailer(b)).message(),
              HasSubstr("over the limit"));
  // Edgebreaker declaring 2^30 faces.
  b = Header(1, 1) + '\0' + Varint(1000) + Varint(1u << 30) +
      std::string(64, '\0');
  EXPECT_THAT(ExpectRejected(WithTrailer(b)).message(),
              HasSubstr("faces, over the limit"));
  // Point cloud declaring 2^31-1 points.
  b = Header(0, 0) + std::string("\xff\xff\xff\x7f", 4) + std::string(32, '\0');
  EXPECT_THAT(ExpectRejected(WithTrailer(b, 2)).message(),
              HasSubstr("over the limit"));
  // Within the limits but not what the receiver's template holds.
  DracoDecodeOptions expect;
  expect.expected_vertices = 6706;
  b = Header(1, 0) + Varint(1) + Varint(6000) + std::string(64, '\0');
  EXPECT_THAT(ExpectRejected(WithTrailer(b), expect).message(),
              HasSubstr("expected 6706"));
  // A real mesh over a tight limit.
  DracoDecodeOptions small;
  small.max_vertices = 1000;
  EXPECT_THAT(
      ExpectRejected(*EncodeDraco(testing::IctNeutral()), small).message(),
      HasSubstr("over the limit of 1000"));
  small = {};
  small.max_input_bytes = 1000;
  EXPECT_THAT(
      ExpectRejected(*EncodeDraco(testing::IctNeutral()), small).message(),
      HasSubstr("bytes, over the limit"));
}

TEST_F(HostileTest, TrailerTampering) {
  auto full = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(full.ok());
  std::string b = *full;
  b.insert(b.size() - 16, "xx");  // padded payload
  EXPECT_EQ(ExpectRejected(b).code(), absl::StatusCode::kDataLoss);
  // Unknown flags with a valid checksum.
  const std::string payload = full->substr(0, full->size() - 16);
  EXPECT_THAT(ExpectRejected(WithTrailer(payload, 0x80)).message(),
              HasSubstr("unknown flags"));
}

TEST_F(HostileTest, CraftedVertexIndexAttribute) {
  // A mesh whose index attribute is replaced by out-of-range values cannot be
  // built with the public encoder; flipping bytes in the attribute region
  // and re-sealing the checksum exercises the decoder's range checks.
  auto full = EncodeDraco(testing::IctNeutral());
  ASSERT_TRUE(full.ok());
  const std::string payload = full->substr(0, full->size() - 16);
  std::mt19937 rng(99);
  for (int i = 0; i < 200; ++i) {
    std::string b = payload;
    const size_t pos = payload.size() / 2 + rng() % (payload.size() / 2);
    b[pos] = static_cast<char>(rng());
    auto m = DecodeDraco(WithTrailer(b));
    if (m.ok()) {
      EXPECT_TRUE(ValidateMesh(*m).ok());
    }
  }
}

}  // namespace
}  // namespace facetune
