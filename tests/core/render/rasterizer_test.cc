#include "core/render/rasterizer.h"

#include <chrono>
#include <iostream>

#include "core/render/colormap.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

constexpr Rgb kWhite{255, 255, 255};

int CountNonBackground(const Image& image, Rgb background) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += image.Pixel(x, y) != background;
  }
  return n;
}

TEST(RasterizerTest, IctFrontViewIsAFaceInTheMiddle) {
  const Mesh& mesh = testing::IctNeutral();
  const auto start = std::chrono::steady_clock::now();
  const Image image = RenderMesh(mesh, nullptr, RenderOptions{});
  const double ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start)
                        .count();
  std::cout << "RenderMesh ICT 512x512: " << ms << " ms\n";
  ASSERT_EQ(image.width, 512);
  ASSERT_EQ(image.height, 512);
  ASSERT_TRUE(image.IsValid());
  for (const auto& [x, y] : {std::pair{0, 0}, {511, 0}, {0, 511}, {511, 511}}) {
    EXPECT_EQ(image.Pixel(x, y), kWhite) << x << "," << y;
  }
  // The centre region (nose, cheeks) is all face, shaded grey.
  for (int y = 236; y < 276; y += 4) {
    for (int x = 236; x < 276; x += 4) {
      const Rgb p = image.Pixel(x, y);
      EXPECT_NE(p, kWhite) << x << "," << y;
      EXPECT_EQ(p.r, p.g);
      EXPECT_EQ(p.g, p.b);
    }
  }
  // The face fills a good part of the frame.
  EXPECT_GT(CountNonBackground(image, kWhite), 512 * 512 / 4);
}

TEST(RasterizerTest, RenderIsDeterministic) {
  const Mesh& mesh = testing::IctNeutral();
  RenderOptions options;
  options.yaw_deg = 30;
  options.width = 300;
  options.height = 200;
  const Image a = RenderMesh(mesh, nullptr, options);
  const Image b = RenderMesh(mesh, nullptr, options);
  EXPECT_TRUE(ImagesEqual(a, b));
  EXPECT_EQ(a.width, 300);
  EXPECT_EQ(a.height, 200);
}

TEST(RasterizerTest, BackViewIsShadedToo) {
  RenderOptions options;
  options.yaw_deg = 180;
  const Image image = RenderMesh(testing::IctNeutral(), nullptr, options);
  EXPECT_GT(CountNonBackground(image, kWhite), 512 * 512 / 4);
  EXPECT_NE(image.Pixel(256, 256), kWhite);
}

TEST(RasterizerTest, VertexColorsAreInterpolated) {
  // A unit square of two triangles, red on the left, blue on the right.
  Mesh mesh;
  mesh.positions.resize(4, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 1, 2, 0, 2, 3;
  const std::vector<Eigen::Vector3f> colors = {
      {1, 0, 0}, {0, 0, 1}, {0, 0, 1}, {1, 0, 0}};
  RenderOptions options;
  options.width = options.height = 64;
  options.margin = 0;
  options.ambient = 0;
  options.diffuse = 1;  // facing the camera: shade 1
  const Image image = RenderMesh(mesh, &colors, options);
  EXPECT_EQ(CountNonBackground(image, kWhite), 64 * 64);
  const Rgb left = image.Pixel(0, 32);
  const Rgb right = image.Pixel(63, 32);
  const Rgb middle = image.Pixel(32, 20);
  EXPECT_GT(left.r, 245);
  EXPECT_LT(left.b, 10);
  EXPECT_GT(right.b, 245);
  EXPECT_LT(right.r, 10);
  EXPECT_NEAR(middle.r, 127, 6);
  EXPECT_NEAR(middle.b, 127, 6);
  // Wrong-sized colours are ignored by RenderMesh, an error when checked.
  const std::vector<Eigen::Vector3f> short_colors(3);
  EXPECT_EQ(RenderMesh(mesh, &short_colors, options).Pixel(32, 32),
            ToRgb8(options.base_color));
  EXPECT_EQ(RenderMeshChecked(mesh, &short_colors, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(RasterizerTest, NearerSurfaceWins) {
  // Two squares, the red one at z = 1 (nearer the +z camera) over blue at 0.
  Mesh mesh;
  mesh.positions.resize(8, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,  //
      0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1;
  mesh.triangles.resize(4, 3);
  mesh.triangles << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  std::vector<Eigen::Vector3f> colors(8, Eigen::Vector3f(0, 0, 1));
  for (int v = 4; v < 8; ++v) colors[v] = Eigen::Vector3f(1, 0, 0);
  RenderOptions options;
  options.width = options.height = 32;
  const Image front = RenderMesh(mesh, &colors, options);
  EXPECT_GT(front.Pixel(16, 16).r, 100);
  EXPECT_EQ(front.Pixel(16, 16).b, 0);
  options.yaw_deg = 180;  // now the blue one is in front
  const Image back = RenderMesh(mesh, &colors, options);
  EXPECT_GT(back.Pixel(16, 16).b, 100);
  EXPECT_EQ(back.Pixel(16, 16).r, 0);
}

TEST(RasterizerTest, HandlesBadInputWithoutCrashing) {
  Mesh mesh;
  mesh.positions.resize(3, 3);
  mesh.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  mesh.triangles.resize(2, 3);
  mesh.triangles << 0, 1, 2, 0, 1, 7;
  EXPECT_EQ(RenderMeshChecked(mesh, nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  const Image image = RenderMesh(mesh, nullptr);
  EXPECT_GT(CountNonBackground(image, kWhite), 0);
  RenderOptions tiny;
  tiny.width = 0;
  EXPECT_EQ(RenderMesh(mesh, nullptr, tiny).width, 0);
  EXPECT_FALSE(RenderMeshChecked(mesh, nullptr, tiny).ok());
  EXPECT_EQ(CountNonBackground(RenderMesh(Mesh{}, nullptr), kWhite), 0);
}

TEST(RasterizerTest, FramingSharesScaleAcrossMeshes) {
  const Mesh& mesh = testing::IctNeutral();
  Mesh small = mesh;
  small.positions *= 0.5f;
  RenderOptions options;
  options.framing =
      Eigen::AlignedBox3f(mesh.positions.colwise().minCoeff().transpose(),
                          mesh.positions.colwise().maxCoeff().transpose());
  const int full =
      CountNonBackground(RenderMesh(mesh, nullptr, options), kWhite);
  const int half =
      CountNonBackground(RenderMesh(small, nullptr, options), kWhite);
  EXPECT_NEAR(static_cast<double>(half) / full, 0.25, 0.03);
}

}  // namespace
}  // namespace facetune
