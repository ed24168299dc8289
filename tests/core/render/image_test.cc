#include "core/render/image.h"

#include "gtest/gtest.h"

namespace facetune {
namespace {

TEST(ImageTest, MakeFillAndPixels) {
  Image image = MakeImage(4, 3, Rgb{1, 2, 3});
  ASSERT_TRUE(image.IsValid());
  EXPECT_EQ(image.rgb.size(), 36u);
  EXPECT_EQ(image.Pixel(3, 2), (Rgb{1, 2, 3}));
  image.SetPixel(1, 2, Rgb{9, 8, 7});
  EXPECT_EQ(image.rgb[image.Index(1, 2)], 9);
  EXPECT_EQ(image.Pixel(1, 2), (Rgb{9, 8, 7}));
  Fill(&image, Rgb{5, 5, 5});
  EXPECT_EQ(image.Pixel(1, 2), (Rgb{5, 5, 5}));
  EXPECT_TRUE(MakeImage(-2, 3).IsValid());
  EXPECT_EQ(MakeImage(-2, 3).width, 0);
}

TEST(ImageTest, FillRectAndBlitClip) {
  Image dst = MakeImage(5, 5);
  FillRect(&dst, 3, 3, 10, 10, Rgb{255, 0, 0});
  EXPECT_EQ(dst.Pixel(4, 4), (Rgb{255, 0, 0}));
  EXPECT_EQ(dst.Pixel(2, 2), (Rgb{0, 0, 0}));

  Image src = MakeImage(3, 2, Rgb{0, 255, 0});
  src.SetPixel(0, 0, Rgb{0, 0, 255});
  Blit(src, -1, -1, &dst);  // only src (1..2, 1) lands, at dst (0..1, 0)
  EXPECT_EQ(dst.Pixel(0, 0), (Rgb{0, 255, 0}));
  EXPECT_EQ(dst.Pixel(1, 0), (Rgb{0, 255, 0}));
  EXPECT_EQ(dst.Pixel(2, 0), (Rgb{0, 0, 0}));
  EXPECT_EQ(dst.Pixel(0, 1), (Rgb{0, 0, 0}));
  Blit(src, 4, 4, &dst);
  EXPECT_EQ(dst.Pixel(4, 4), (Rgb{0, 0, 255}));
  Blit(src, 100, 100, &dst);  // fully outside: no-op
  EXPECT_TRUE(dst.IsValid());
}

}  // namespace
}  // namespace facetune
