// core/util/compression.h: xz round trips and refuses corrupt, truncated,
// padded or oversized streams; byte planes are the documented transpose and
// JoinBytePlanes undoes them.
#include "core/util/compression.h"

#include <string>

#include "gtest/gtest.h"

namespace facetune {
namespace {

std::string Sample() {
  std::string s;
  for (int i = 0; i < 100000; ++i) s.push_back(static_cast<char>(i % 251));
  return s;
}

TEST(CompressionTest, XzRoundTripsAndShrinksRepetitiveData) {
  const std::string data = Sample();
  auto xz = XzCompress(data);
  ASSERT_TRUE(xz.ok()) << xz.status();
  EXPECT_LT(xz->size(), data.size() / 20);
  auto back = XzDecompress(*xz, data.size());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(*back, data);
  auto empty = XzDecompress(*XzCompress(""), 0);
  ASSERT_TRUE(empty.ok()) << empty.status();
  EXPECT_EQ(*empty, "");
}

TEST(CompressionTest, BadStreamsAreDataLoss) {
  const std::string data = Sample();
  const std::string xz = *XzCompress(data);
  std::string flipped = xz;
  flipped[xz.size() / 2] ^= 0x40;
  for (const std::string& bad :
       {xz.substr(0, xz.size() - 1), flipped, xz + "x", std::string("plain")}) {
    auto r = XzDecompress(bad, data.size());
    EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << r.status();
  }
  auto big = XzDecompress(xz, data.size() - 1);
  EXPECT_EQ(big.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(big.status().message().find("more than"), std::string::npos)
      << big.status();
}

TEST(CompressionTest, BytePlanesTransposeElementsAndKeepTheTail) {
  EXPECT_EQ(SplitBytePlanes("abcdABCDx", 4), "aAbBcCdDx");
  EXPECT_EQ(SplitBytePlanes("aAbB", 2), "abAB");
  EXPECT_EQ(JoinBytePlanes("aAbBcCdDx", 4), "abcdABCDx");
  const std::string data = Sample();
  for (int width : {1, 2, 3, 4, 8}) {
    EXPECT_EQ(JoinBytePlanes(SplitBytePlanes(data, width), width), data);
  }
}

}  // namespace
}  // namespace facetune
