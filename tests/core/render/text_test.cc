#include "core/render/text.h"

#include "gtest/gtest.h"

namespace facetune {
namespace {

int CountColor(const Image& image, Rgb c) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += image.Pixel(x, y) == c;
  }
  return n;
}

TEST(TextTest, DrawTextChangesPixelsInsideItsBox) {
  Image image = MakeImage(100, 40, Rgb{255, 255, 255});
  const Rgb red{255, 0, 0};
  const std::string label = "jawOpen 1.5mm";
  DrawText(&image, 3, 4, label, 2, red);
  const int inked = CountColor(image, red);
  EXPECT_GT(inked, 50);
  // Nothing outside the text box.
  const int w = TextWidth(label, 2);
  const int h = TextHeight(label, 2);
  EXPECT_EQ(w, (13 * 6 - 1) * 2);
  EXPECT_EQ(h, 14);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      if (x >= 3 && x < 3 + w && y >= 4 && y < 4 + h) continue;
      ASSERT_NE(image.Pixel(x, y), red) << x << "," << y;
    }
  }
  // A space draws nothing; an unknown byte draws a box; scale 2 inks 4x.
  Image blank = MakeImage(20, 20, Rgb{0, 0, 0});
  DrawText(&blank, 0, 0, " ", 1, red);
  EXPECT_EQ(CountColor(blank, red), 0);
  DrawText(&blank, 0, 0, "\x01", 1, red);
  EXPECT_EQ(CountColor(blank, red), 2 * 5 + 2 * 5);
  Image one = MakeImage(20, 20), two = MakeImage(20, 20);
  DrawText(&one, 0, 0, "8", 1, red);
  DrawText(&two, 0, 0, "8", 2, red);
  EXPECT_EQ(CountColor(two, red), 4 * CountColor(one, red));
}

TEST(TextTest, EveryListedCharacterHasAGlyph) {
  const std::string chars =
      "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
      "._- :/%()";
  Image box = MakeImage(10, 10);
  DrawText(&box, 0, 0, "\x01", 1, Rgb{255, 0, 0});
  for (const char c : chars) {
    Image image = MakeImage(10, 10);
    DrawText(&image, 0, 0, std::string(1, c), 1, Rgb{255, 0, 0});
    EXPECT_FALSE(ImagesEqual(image, box)) << c;
    if (c != ' ') {
      EXPECT_GT(CountColor(image, Rgb{255, 0, 0}), 0) << c;
    }
  }
}

TEST(TextTest, ClipsAtImageEdges) {
  Image image = MakeImage(8, 8);
  DrawText(&image, -3, 5, "W_%", 3, Rgb{0, 255, 0});
  EXPECT_TRUE(image.IsValid());
  EXPECT_EQ(TextWidth("", 1), 0);
  EXPECT_EQ(TextWidth("ab\nabc", 1), 17);
  EXPECT_EQ(TextHeight("ab\nabc", 1), 15);
}

}  // namespace
}  // namespace facetune
