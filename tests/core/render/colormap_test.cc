#include "core/render/colormap.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace facetune {
namespace {

TEST(ColormapTest, EndpointsAreTheKnownColours) {
  // Turbo runs from dark blue-ish to dark red, viridis from purple to yellow.
  const Eigen::Vector3f t0 = MapColor(0, Colormap::kTurbo);
  const Eigen::Vector3f t1 = MapColor(1, Colormap::kTurbo);
  EXPECT_NEAR(t0.x(), 0.19f, 0.06f);
  EXPECT_NEAR(t0.z(), 0.23f, 0.13f);
  EXPECT_NEAR(t1.x(), 0.48f, 0.09f);
  EXPECT_LT(t1.y(), 0.06f);
  EXPECT_LT(t1.z(), 0.02f);
  const Eigen::Vector3f v0 = MapColor(0, Colormap::kViridis);
  const Eigen::Vector3f v1 = MapColor(1, Colormap::kViridis);
  EXPECT_TRUE(v0.isApprox(Eigen::Vector3f(0.267f, 0.005f, 0.329f), 0.05f));
  EXPECT_TRUE(v1.isApprox(Eigen::Vector3f(0.993f, 0.906f, 0.144f), 0.05f));
  // Turbo's middle is green-ish and bright.
  const Eigen::Vector3f mid = MapColor(0.5f);
  EXPECT_GT(mid.y(), 0.8f);
  for (float t = 0; t <= 1; t += 0.01f) {
    const Eigen::Vector3f c = MapColor(t);
    EXPECT_TRUE((c.array() >= 0).all() && (c.array() <= 1).all()) << t;
  }
}

TEST(ColormapTest, ScalarsClamp) {
  EXPECT_EQ(ScalarColor(0, 2), MapColor(0));
  EXPECT_EQ(ScalarColor(2, 2), MapColor(1));
  EXPECT_EQ(ScalarColor(5, 2), MapColor(1));
  EXPECT_EQ(ScalarColor(-1, 2), MapColor(0));
  EXPECT_EQ(ScalarColor(1, 2), MapColor(0.5f));
  EXPECT_EQ(ScalarColor(std::numeric_limits<float>::infinity(), 2),
            MapColor(1));
  EXPECT_EQ(ScalarColor(std::nanf(""), 2), NanColor());
  EXPECT_EQ(ScalarColor(1, 0), MapColor(1));
  EXPECT_EQ(ScalarColor(0, 0), MapColor(0));
  EXPECT_EQ(MapColor(std::nanf("")), Eigen::Vector3f(1, 0, 1));
}

TEST(ColormapTest, ErrorColorsPerVertex) {
  const std::vector<Eigen::Vector3f> colors =
      ErrorColors({0.0f, 1.0f, 3.0f, 10.0f}, 3.0f);
  ASSERT_EQ(colors.size(), 4u);
  EXPECT_EQ(colors[0], MapColor(0));
  EXPECT_EQ(colors[2], MapColor(1));
  EXPECT_EQ(colors[3], MapColor(1));
  EXPECT_EQ(ToRgb8(Eigen::Vector3f(0, 0.5f, 2)), (Rgb{0, 128, 255}));
}

TEST(ColormapTest, ColorBarLayoutAndEnds) {
  ColorBarOptions options;
  options.max_value = 2.5f;
  const Image bar = ColorBar(options);
  ASSERT_TRUE(bar.IsValid());
  EXPECT_EQ(bar.width, 256);
  EXPECT_EQ(bar.height, 3 * 6 + 16 + 7 * 2);
  EXPECT_EQ(bar.Pixel(6, 10), ToRgb8(MapColor(0)));
  EXPECT_EQ(bar.Pixel(249, 10), ToRgb8(MapColor(1)));
  // Labels are drawn under both ends.
  int dark_left = 0, dark_right = 0;
  for (int y = 28; y < bar.height; ++y) {
    for (int x = 0; x < 60; ++x) dark_left += bar.Pixel(x, y).r == 0;
    for (int x = 196; x < 256; ++x) dark_right += bar.Pixel(x, y).r == 0;
  }
  EXPECT_GT(dark_left, 10);
  EXPECT_GT(dark_right, 10);
}

TEST(ColormapTest, WithColorBarCentresTheBarUnderTheImage) {
  const Image image = MakeImage(1000, 40, Rgb{10, 20, 30});
  ColorBarOptions options;
  options.width = 512;
  options.max_value = 3.0f;
  const Image bar = ColorBar(options);
  const Image out = WithColorBar(image, 3.0f);
  ASSERT_EQ(out.width, 1000);
  ASSERT_EQ(out.height, 40 + bar.height);
  EXPECT_EQ(out.Pixel(999, 39), (Rgb{10, 20, 30}));
  const int left = (1000 - 512) / 2;
  for (int y = 0; y < bar.height; ++y) {
    for (int x = 0; x < bar.width; x += 37) {
      ASSERT_EQ(out.Pixel(left + x, 40 + y), bar.Pixel(x, y)) << x << "," << y;
    }
  }
  EXPECT_EQ(out.Pixel(left - 1, 40 + 10), (Rgb{255, 255, 255}));
  // A narrow image gets a bar of its own width.
  EXPECT_EQ(WithColorBar(MakeImage(100, 5), 1.0f).width, 100);
}

}  // namespace
}  // namespace facetune
