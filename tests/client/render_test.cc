// `facetune render` (client/render.h): contact sheets of mesh files, shared
// framing, colouring by distance to a reference, and its errors.
#include "client/render.h"

#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "core/mesh/mesh_io.h"
#include "core/render/png.h"
#include "core/util/file.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

constexpr Rgb kWhite{255, 255, 255};

// Pixels that are neither background nor grey (r == g == b): coloured ones.
int CountColoured(const Image& image) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      const Rgb p = image.Pixel(x, y);
      n += !(p.r == p.g && p.g == p.b);
    }
  }
  return n;
}

int CountNonWhite(const Image& image, int x0, int y0, int w, int h) {
  int n = 0;
  for (int y = y0; y < y0 + h; ++y) {
    for (int x = x0; x < x0 + w; ++x) n += image.Pixel(x, y) != kWhite;
  }
  return n;
}

class RenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir();
    neutral_ = dir_ + "/neutral.obj";
    ASSERT_TRUE(WriteMesh(neutral_, testing::IctNeutral()).ok());
    // The template with its lower half pushed forward 5 mm, and the template
    // at half size.
    Mesh moved = testing::IctNeutral();
    const float mid_y = (moved.positions.col(1).minCoeff() +
                         moved.positions.col(1).maxCoeff()) /
                        2;
    for (Eigen::Index v = 0; v < moved.positions.rows(); ++v) {
      if (moved.positions(v, 1) < mid_y) moved.positions(v, 2) += 5.0f;
    }
    moved_ = dir_ + "/moved.ply";
    ASSERT_TRUE(WriteMesh(moved_, moved).ok());
    Mesh small = testing::IctNeutral();
    small.positions *= 0.5f;
    small_ = dir_ + "/small.drc";
    ASSERT_TRUE(WriteMesh(small_, small).ok());
  }

  std::string dir_, neutral_, moved_, small_;
};

TEST_F(RenderTest, SheetOfTilesWithLabelsWrittenAsPng) {
  RenderCommand c;
  c.inputs = {neutral_, moved_, small_};
  c.output = dir_ + "/sheet.png";
  c.tile = 64;
  c.columns = 2;
  std::ostringstream out;
  ASSERT_TRUE(RunRender(c, out).ok());
  EXPECT_TRUE(absl::StrContains(out.str(), "3 meshes")) << out.str();

  auto png = ReadFileToString(c.output, 1 << 24);
  ASSERT_TRUE(png.ok()) << png.status();
  auto image = DecodePng(*png);
  ASSERT_TRUE(image.ok()) << image.status();
  // contact_sheet.h: 2 columns, 2 rows of 64 + label (8 + 7 * 2) pixels,
  // padding 8.
  EXPECT_EQ(image->width, 2 * 64 + 3 * 8);
  EXPECT_EQ(image->height, 2 * (64 + 8 + 14) + 3 * 8);
  // Every tile has a face in it; without --reference nothing is coloured.
  EXPECT_GT(CountNonWhite(*image, 8, 8, 64, 64), 500);
  EXPECT_GT(CountNonWhite(*image, 8 + 64 + 8, 8, 64, 64), 500);
  EXPECT_EQ(CountColoured(*image), 0);
}

TEST_F(RenderTest, SharedFramingKeepsRelativeScale) {
  RenderCommand c;
  c.inputs = {neutral_, small_};
  c.output = dir_ + "/x.png";
  c.tile = 96;
  c.yaw_deg = 0;
  auto shared = RenderMeshFiles(c);
  ASSERT_TRUE(shared.ok()) << shared.status();
  const int big = CountNonWhite(*shared, 8, 8, 96, 96);
  const int small = CountNonWhite(*shared, 8 + 96 + 8, 8, 96, 96);
  // Half the size: about a quarter of the pixels.
  EXPECT_LT(small, big / 2);

  c.shared_framing = false;  // each tile fitted to its mesh: the same picture
  auto own = RenderMeshFiles(c);
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_NEAR(CountNonWhite(*own, 8 + 96 + 8, 8, 96, 96),
              CountNonWhite(*own, 8, 8, 96, 96), 50);
}

TEST_F(RenderTest, ReferenceColoursByDistanceAndAddsAColourBar) {
  RenderCommand c;
  c.inputs = {neutral_, moved_};
  c.output = dir_ + "/ref.png";
  c.tile = 64;
  c.reference = neutral_;
  c.max_mm = 8;
  auto image = RenderMeshFiles(c);
  ASSERT_TRUE(image.ok()) << image.status();
  RenderCommand plain = c;
  plain.reference.clear();
  auto without = RenderMeshFiles(plain);
  ASSERT_TRUE(without.ok());
  EXPECT_EQ(image->width, without->width);
  EXPECT_GT(image->height, without->height);  // the colour bar
  // The neutral tile is at distance 0 (the Turbo map's dark blue end), the
  // moved one is coloured as well: both tiles are coloured now.
  EXPECT_GT(CountColoured(*image), 1000);
  // The moved tile differs from the neutral one (5 mm of the 8 mm scale).
  int differ = 0;
  for (int y = 8; y < 8 + 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      differ += image->Pixel(8 + x, y) != image->Pixel(8 + 64 + 8 + x, y);
    }
  }
  EXPECT_GT(differ, 300);
}

TEST_F(RenderTest, ErrorsNameTheProblem) {
  auto expect = [&](const RenderCommand& c, absl::StatusCode code,
                    const std::string& substring) {
    auto r = RenderMeshFiles(c);
    ASSERT_FALSE(r.ok()) << substring;
    EXPECT_EQ(r.status().code(), code) << r.status();
    EXPECT_TRUE(absl::StrContains(r.status().message(), substring))
        << r.status();
  };
  RenderCommand c;
  c.output = dir_ + "/e.png";
  expect(c, absl::StatusCode::kInvalidArgument, "no inputs");
  c.inputs = {neutral_};
  c.output = dir_ + "/e.jpg";
  expect(c, absl::StatusCode::kInvalidArgument, "must be a .png");
  c.output = dir_ + "/e.png";
  c.labels = {"a", "b"};
  expect(c, absl::StatusCode::kInvalidArgument, "2 labels for 1 inputs");
  c.labels.clear();
  c.inputs = {dir_ + "/missing.obj"};
  expect(c, absl::StatusCode::kNotFound, "missing.obj");
  const std::string tri = dir_ + "/tri.obj";
  ASSERT_TRUE(
      WriteFileAtomically(tri, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").ok());
  c.inputs = {tri};
  c.reference = neutral_;
  expect(c, absl::StatusCode::kInvalidArgument,
         "has 3 vertices, the reference " + neutral_ + " has 6706");
  c.reference.clear();
  c.tile = 8;
  expect(c, absl::StatusCode::kInvalidArgument, "tile size 8");
}

}  // namespace
}  // namespace facetune
