#include "core/render/png.h"

#include <zlib.h>

#include <cstring>
#include <random>

#include "core/util/file.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

Image RandomImage(int w, int h, uint32_t seed) {
  std::mt19937 rng(seed);
  Image image = MakeImage(w, h);
  for (uint8_t& b : image.rgb) b = static_cast<uint8_t>(rng());
  return image;
}

uint32_t U32(const std::string& s, size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data() + at);
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
         (uint32_t{p[2]} << 8) | p[3];
}

TEST(PngTest, RoundTripEqualsInput) {
  for (const auto& [w, h] : {std::pair{1, 1}, {7, 3}, {64, 33}, {300, 2}}) {
    const Image image = RandomImage(w, h, w * 1000 + h);
    auto png = EncodePng(image);
    ASSERT_TRUE(png.ok()) << png.status();
    auto back = DecodePng(*png);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_TRUE(ImagesEqual(image, *back)) << w << "x" << h;
  }
  // Every compression level, including "store".
  const Image image = RandomImage(20, 20, 7);
  for (int level = 0; level <= 9; ++level) {
    auto png = EncodePng(image, PngOptions{level});
    ASSERT_TRUE(png.ok());
    auto back = DecodePng(*png);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_TRUE(ImagesEqual(image, *back));
  }
}

TEST(PngTest, SignatureAndHeader) {
  const Image image = RandomImage(640, 480, 1);
  auto png = EncodePng(image);
  ASSERT_TRUE(png.ok());
  ASSERT_GT(png->size(), 8u + 25u + 12u + 12u);
  EXPECT_EQ(png->substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(U32(*png, 8), 13u);  // IHDR length
  EXPECT_EQ(png->substr(12, 4), "IHDR");
  EXPECT_EQ(U32(*png, 16), 640u);
  EXPECT_EQ(U32(*png, 20), 480u);
  EXPECT_EQ(png->substr(24, 5), std::string("\x08\x02\x00\x00\x00", 5));
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0, reinterpret_cast<const Bytef*>(png->data() + 12), 4 + 13));
  EXPECT_EQ(U32(*png, 29), crc);
  EXPECT_EQ(png->substr(37, 4), "IDAT");
  EXPECT_EQ(png->substr(png->size() - 12),
            std::string("\0\0\0\0IEND\xae\x42\x60\x82", 12));
}

TEST(PngTest, WritePngWritesDecodableFile) {
  const Image image = RandomImage(16, 9, 3);
  const std::string path = testing::TempDir() + "/a.png";
  ASSERT_TRUE(WritePng(path, image).ok());
  auto bytes = ReadFileToString(path);
  ASSERT_TRUE(bytes.ok());
  auto back = DecodePng(*bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(ImagesEqual(image, *back));
}

TEST(PngTest, EncodeRejectsInvalidImages) {
  Image bad = MakeImage(4, 4);
  bad.rgb.pop_back();
  EXPECT_EQ(EncodePng(bad).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(EncodePng(Image{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(EncodePng(MakeImage(2, 2), PngOptions{12}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Rewrites the CRC of the chunk whose type starts at `type_at`.
void FixCrc(std::string* png, size_t type_at) {
  const uint32_t length = U32(*png, type_at - 4);
  const uint32_t crc = static_cast<uint32_t>(crc32(
      0, reinterpret_cast<const Bytef*>(png->data() + type_at), 4 + length));
  for (int i = 0; i < 4; ++i) {
    (*png)[type_at + 4 + length + i] = static_cast<char>(crc >> (24 - 8 * i));
  }
}

TEST(PngTest, DecodeRejectsOtherPngsClearly) {
  auto good = EncodePng(RandomImage(5, 4, 2));
  ASSERT_TRUE(good.ok());
  auto expect_error = [](const std::string& png, const std::string& what) {
    auto r = DecodePng(png);
    ASSERT_FALSE(r.ok()) << what;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << what;
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status();
  };
  expect_error("not a png", "signature");
  expect_error(good->substr(0, good->size() - 5), "");
  std::string bad_crc = *good;
  bad_crc[30] ^= 1;
  expect_error(bad_crc, "CRC");
  std::string rgba = *good;
  rgba[25] = 6;  // colour type RGBA
  FixCrc(&rgba, 12);
  expect_error(rgba, "8-bit RGB");
  std::string sixteen = *good;
  sixteen[24] = 16;
  FixCrc(&sixteen, 12);
  expect_error(sixteen, "8-bit RGB");
  std::string interlaced = *good;
  interlaced[28] = 1;
  FixCrc(&interlaced, 12);
  expect_error(interlaced, "interlaced");
  expect_error(*good + "x", "");
}

TEST(PngTest, DecodeSurvivesCorruptionAndTruncation) {
  auto good = EncodePng(RandomImage(9, 7, 5));
  ASSERT_TRUE(good.ok());
  for (size_t n = 0; n < good->size(); ++n) {
    EXPECT_FALSE(DecodePng(good->substr(0, n)).ok()) << n;
  }
  // Corrupt bytes inside IHDR or IDAT and repair the CRC, so the decoder
  // itself (not the CRC check) has to cope.
  const uint32_t idat_length = U32(*good, 33);
  std::mt19937 rng(1);
  for (int trial = 0; trial < 300; ++trial) {
    std::string png = *good;
    const bool header = trial % 4 == 0;
    const size_t at = header ? 16 + rng() % 13 : 41 + rng() % idat_length;
    png[at] = static_cast<char>(rng());
    FixCrc(&png, header ? 12 : 37);
    auto r = DecodePng(png);
    if (r.ok()) {
      EXPECT_TRUE(r->IsValid());
    }
  }
}

TEST(PngTest, DecodeHonoursPixelLimit) {
  auto png = EncodePng(MakeImage(100, 100));
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(DecodePng(*png, PngDecodeOptions{100}).status().code(),
            absl::StatusCode::kResourceExhausted);
}

TEST(PngTest, DecodesAllStandardRowFilters) {
  // Rows filtered by hand with Sub, Up, Average and Paeth.
  const Image image = RandomImage(6, 5, 11);
  const size_t stride = 18;
  std::string raw;
  auto px = [&](int y, int i) -> int {
    return (y < 0 || i < 0) ? 0 : image.rgb[y * stride + i];
  };
  for (int y = 0; y < 5; ++y) {
    const int filter = y % 5;  // 0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth
    raw.push_back(static_cast<char>(filter));
    for (int i = 0; i < static_cast<int>(stride); ++i) {
      const int a = px(y, i - 3), b = px(y - 1, i), c = px(y - 1, i - 3);
      int pred = 0;
      if (filter == 1) pred = a;
      if (filter == 2) pred = b;
      if (filter == 3) pred = (a + b) / 2;
      if (filter == 4) {
        const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b),
                  pc = std::abs(p - c);
        pred = (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
      }
      raw.push_back(static_cast<char>(px(y, i) - pred));
    }
  }
  uLongf size = compressBound(raw.size());
  std::string z(size, '\0');
  ASSERT_EQ(
      compress2(reinterpret_cast<Bytef*>(z.data()), &size,
                reinterpret_cast<const Bytef*>(raw.data()), raw.size(), 9),
      Z_OK);
  z.resize(size);
  // Splice our IDAT into an encoder-made PNG of the same size.
  auto png = EncodePng(MakeImage(6, 5));
  ASSERT_TRUE(png.ok());
  const std::string head = png->substr(0, 33);
  std::string idat;
  for (int i = 0; i < 4; ++i) {
    idat.push_back(static_cast<char>(z.size() >> (24 - 8 * i)));
  }
  idat += "IDAT" + z + "0000";
  std::string spliced = head + idat + png->substr(png->size() - 12);
  FixCrc(&spliced, 37);
  auto back = DecodePng(spliced);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(ImagesEqual(image, *back));
}

}  // namespace
}  // namespace facetune
