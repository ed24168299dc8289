#include "core/topology/serialize.h"

#include <zlib.h>

#include <cstring>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/topology/test_meshes.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

using ::testing::HasSubstr;

std::string Message(const absl::Status& s) { return std::string(s.message()); }

// Rewrites the trailing CRC so that a deliberate edit passes the CRC check
// and reaches the structural checks.
void Reseal(std::string* bytes) {
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(bytes->data()),
            static_cast<uInt>(bytes->size() - 4)));
  for (int k = 0; k < 4; ++k) {
    (*bytes)[bytes->size() - 4 + k] = static_cast<char>(crc >> (8 * k));
  }
}

void PutU64(std::string* bytes, size_t at, uint64_t v) {
  for (int k = 0; k < 8; ++k)
    (*bytes)[at + k] = static_cast<char>(v >> (8 * k));
}

MeshHierarchy SmallHierarchy() {
  HierarchyOptions o;
  o.levels = 2;
  auto h = BuildHierarchy(testing::Grid(9), o);
  EXPECT_TRUE(h.ok()) << h.status();
  return *std::move(h);
}

TEST(SerializeTest, IctHierarchyRoundTrip) {
  auto h = BuildHierarchy(testing::IctNeutral());
  ASSERT_TRUE(h.ok()) << h.status();
  const std::string bytes = SerializeHierarchy(*h);
  ASSERT_OK_AND_ASSIGN(back, DeserializeHierarchy(bytes));
  EXPECT_TRUE(HierarchiesEqual(*h, back));
  EXPECT_EQ(SerializeHierarchy(back), bytes);
}

TEST(SerializeTest, IctSpiralsRoundTrip) {
  SpiralOptions o;
  o.length = 12;
  o.dilation = 2;
  ASSERT_OK_AND_ASSIGN(s, ComputeSpirals(testing::IctNeutral(), o));
  const std::string bytes = SerializeSpirals(s);
  EXPECT_EQ(bytes.size(), 24 + 24 + 4 * s.indices.size() + 4);
  ASSERT_OK_AND_ASSIGN(back, DeserializeSpirals(bytes));
  EXPECT_TRUE(SpiralsEqual(s, back));
}

TEST(SerializeTest, EveryTruncationIsRejected) {
  const std::string bytes = SerializeHierarchy(SmallHierarchy());
  for (size_t n = 0; n < bytes.size(); ++n) {
    const auto r = DeserializeHierarchy(absl::string_view(bytes.data(), n));
    ASSERT_FALSE(r.ok()) << n;
    ASSERT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << n;
  }
  const std::string spirals =
      SerializeSpirals(*ComputeSpirals(testing::Grid(4)));
  for (size_t n = 0; n < spirals.size(); ++n) {
    ASSERT_FALSE(DeserializeSpirals(absl::string_view(spirals.data(), n)).ok())
        << n;
  }
}

TEST(SerializeTest, EveryFlippedByteIsRejected) {
  const std::string bytes = SerializeHierarchy(SmallHierarchy());
  for (size_t at = 0; at < bytes.size(); ++at) {
    std::string bad = bytes;
    bad[at] = static_cast<char>(bad[at] ^ 0x5a);
    ASSERT_FALSE(DeserializeHierarchy(bad).ok()) << at;
  }
  std::string bad = bytes;
  bad[bytes.size() / 2] ^= 1;
  const auto r = DeserializeHierarchy(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(Message(r.status()), HasSubstr("CRC-32 mismatch"));
}

TEST(SerializeTest, MagicVersionAndKindAreChecked) {
  const std::string bytes = SerializeHierarchy(SmallHierarchy());
  const auto as_spirals = DeserializeSpirals(bytes);
  ASSERT_FALSE(as_spirals.ok());
  EXPECT_THAT(Message(as_spirals.status()), HasSubstr("bad magic"));
  std::string v2 = bytes;
  v2[8] = 2;
  Reseal(&v2);
  const auto r = DeserializeHierarchy(v2);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(Message(r.status()), HasSubstr("unsupported hierarchy format"));
  std::string longer = bytes + "x";
  EXPECT_THAT(Message(DeserializeHierarchy(longer).status()),
              HasSubstr("trailing bytes"));
}

// Edits that keep a valid CRC must still fail on structure, without
// allocating what a forged count announces.
TEST(SerializeTest, ForgedStructureIsRejected) {
  const MeshHierarchy h = SmallHierarchy();
  const std::string bytes = SerializeHierarchy(h);
  constexpr size_t kPayload = 24;
  // Input vertex count forged to 2^60.
  std::string huge = bytes;
  PutU64(&huge, kPayload + 8, uint64_t{1} << 60);
  Reseal(&huge);
  const auto r1 = DeserializeHierarchy(huge);
  ASSERT_FALSE(r1.ok());
  EXPECT_EQ(r1.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(Message(r1.status()), HasSubstr("truncated"));
  // An input triangle index out of range.
  std::string index = bytes;
  const size_t tri0 = kPayload + 8 + 16 + 12 * h.input.num_vertices();
  index[tri0] = 100;
  Reseal(&index);
  const auto r2 = DeserializeHierarchy(index);
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(r2.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(Message(r2.status()), HasSubstr("input mesh"));
  // A spiral index out of range.
  std::string sp = SerializeSpirals(*ComputeSpirals(testing::Grid(4)));
  sp[kPayload + 24] = 99;
  Reseal(&sp);
  const auto r3 = DeserializeSpirals(sp);
  ASSERT_FALSE(r3.ok());
  EXPECT_THAT(Message(r3.status()), HasSubstr("outside [0, 16)"));
}

}  // namespace
}  // namespace facetune
