#include "core/render/contact_sheet.h"

#include "gtest/gtest.h"

namespace facetune {
namespace {

TEST(ContactSheetTest, SizeArithmetic) {
  const std::vector<Image> tiles(5, MakeImage(40, 30, Rgb{10, 20, 30}));
  ContactSheetOptions options;
  options.padding = 4;
  options.label_scale = 1;
  const Image sheet =
      ContactSheet(tiles, {"a", "b", "c", "d", "e"}, 3, options);
  // 3 columns, 2 rows; label strip 4 + 7.
  EXPECT_EQ(sheet.width, 3 * 40 + 4 * 4);
  EXPECT_EQ(sheet.height, 2 * (30 + 11) + 3 * 4);
  EXPECT_TRUE(sheet.IsValid());
  // Tile 4 (row 1, column 1) starts at (4 + 44, 4 + 45).
  EXPECT_EQ(sheet.Pixel(48, 49), (Rgb{10, 20, 30}));
  EXPECT_EQ(sheet.Pixel(47, 49), (Rgb{255, 255, 255}));
  // The sixth cell is empty.
  EXPECT_EQ(sheet.Pixel(4 + 2 * 44 + 5, 49 + 5), (Rgb{255, 255, 255}));

  // No labels: no label strip. More columns than tiles: one row of 5.
  const Image row = ContactSheet(tiles, {}, 10, options);
  EXPECT_EQ(row.width, 5 * 40 + 6 * 4);
  EXPECT_EQ(row.height, 30 + 2 * 4);
  EXPECT_EQ(ContactSheet({}, {}, 3).width, 0);
  // Default options and mixed tile sizes: cells as big as the largest tile.
  const Image mixed =
      ContactSheet({MakeImage(10, 10), MakeImage(20, 5)}, {"x"}, 1);
  EXPECT_EQ(mixed.width, 20 + 2 * 8);
  EXPECT_EQ(mixed.height, 2 * (10 + 8 + 14) + 3 * 8);
}

TEST(ContactSheetTest, LabelsAreDrawnUnderTiles) {
  const std::vector<Image> tiles(2, MakeImage(60, 20, Rgb{200, 200, 200}));
  const Image with = ContactSheet(tiles, {"left", "right"}, 2);
  const Image without = ContactSheet(tiles, {"", ""}, 2);
  EXPECT_NE(with.height, without.height);
  int dark = 0;
  for (int y = 8 + 20; y < with.height; ++y) {
    for (int x = 0; x < with.width; ++x) dark += with.Pixel(x, y).r == 0;
  }
  EXPECT_GT(dark, 40);
}

}  // namespace
}  // namespace facetune
