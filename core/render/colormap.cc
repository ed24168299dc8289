#include "core/render/colormap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/render/text.h"

namespace facetune {
namespace {

// Polynomial in t with coefficients c[0] + c[1] t + ..., per channel.
template <int N>
float Poly(const float (&c)[N], float t) {
  float v = c[N - 1];
  for (int i = N - 2; i >= 0; --i) v = v * t + c[i];
  return v;
}

Eigen::Vector3f Turbo(float t) {
  // The widely used degree-5 polynomial fit of Turbo (A. Mikhailov, 2019).
  static constexpr float kR[] = {0.13572138f,   4.61539260f,    -42.66032258f,
                                 132.13108234f, -152.94239396f, 59.28637943f};
  static constexpr float kG[] = {0.09140261f,   2.19418839f, 4.84296658f,
                                 -14.18503333f, 4.27729857f, 2.82956604f};
  static constexpr float kB[] = {0.10667330f,   12.64194608f,  -60.58204836f,
                                 110.36276771f, -89.90310912f, 27.34824973f};
  return Eigen::Vector3f(Poly(kR, t), Poly(kG, t), Poly(kB, t));
}

Eigen::Vector3f Viridis(float t) {
  // Polynomial fit of matplotlib's viridis (degree 6).
  static constexpr float kR[] = {0.2777273272f,  0.1050930431f, -0.3308618287f,
                                 -4.6342304990f, 6.2282699363f, 4.7763849977f,
                                 -5.4354558559f};
  static constexpr float kG[] = {
      0.0054073445f,  1.4046135299f,   0.2148475595f, -5.7991009734f,
      14.1799333668f, -13.7451453777f, 4.6458526122f};
  static constexpr float kB[] = {
      0.3340998053f,  1.3845901626f,   0.0950951630f, -19.3324409563f,
      56.6905526007f, -65.3530326334f, 26.3124352496f};
  return Eigen::Vector3f(Poly(kR, t), Poly(kG, t), Poly(kB, t));
}

std::string FormatLabel(float value, int decimals, const std::string& unit) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", std::clamp(decimals, 0, 9),
                static_cast<double>(value));
  std::string label = buf;
  if (!unit.empty()) label += " " + unit;
  return label;
}

}  // namespace

Eigen::Vector3f NanColor() { return Eigen::Vector3f(1.0f, 0.0f, 1.0f); }

Eigen::Vector3f MapColor(float t, Colormap map) {
  if (std::isnan(t)) return NanColor();
  t = std::clamp(t, 0.0f, 1.0f);
  const Eigen::Vector3f c = map == Colormap::kViridis ? Viridis(t) : Turbo(t);
  return c.cwiseMax(0.0f).cwiseMin(1.0f);
}

Eigen::Vector3f ScalarColor(float value, float max_value, Colormap map) {
  if (std::isnan(value)) return NanColor();
  if (!(max_value > 0)) return MapColor(value > 0 ? 1.0f : 0.0f, map);
  return MapColor(value / max_value, map);
}

std::vector<Eigen::Vector3f> ErrorColors(
    const std::vector<float>& per_vertex_error_mm, float max_mm, Colormap map) {
  std::vector<Eigen::Vector3f> colors;
  colors.reserve(per_vertex_error_mm.size());
  for (const float e : per_vertex_error_mm) {
    colors.push_back(ScalarColor(e, max_mm, map));
  }
  return colors;
}

Rgb ToRgb8(const Eigen::Vector3f& color) {
  auto channel = [](float v) {
    if (std::isnan(v)) v = 0;
    return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255));
  };
  return Rgb{channel(color.x()), channel(color.y()), channel(color.z())};
}

Image ColorBar(const ColorBarOptions& options) {
  const int scale = std::max(options.text_scale, 1);
  const int margin = std::max(options.margin, 0);
  const int bar_height = std::max(options.bar_height, 1);
  const int width = std::max(options.width, 2 * margin + 2);
  const int height = 3 * margin + bar_height + 7 * scale;
  Image image = MakeImage(width, height, options.background);
  const int bar_width = width - 2 * margin;
  for (int i = 0; i < bar_width; ++i) {
    const float t = bar_width > 1 ? static_cast<float>(i) / (bar_width - 1) : 0;
    FillRect(&image, margin + i, margin, 1, bar_height,
             ToRgb8(MapColor(t, options.map)));
  }
  const int text_y = 2 * margin + bar_height;
  const std::string lo =
      FormatLabel(options.min_value, options.decimals, options.unit);
  const std::string hi =
      FormatLabel(options.max_value, options.decimals, options.unit);
  DrawText(&image, margin, text_y, lo, scale, options.text_color);
  DrawText(&image, width - margin - TextWidth(hi, scale), text_y, hi, scale,
           options.text_color);
  return image;
}

Image WithColorBar(const Image& image, float max_mm) {
  ColorBarOptions options;
  options.width = std::min(image.width, 512);
  options.max_value = max_mm;
  const Image bar = ColorBar(options);
  Image out =
      MakeImage(image.width, image.height + bar.height, Rgb{255, 255, 255});
  Blit(image, 0, 0, &out);
  Blit(bar, (image.width - bar.width) / 2, image.height, &out);
  return out;
}

}  // namespace facetune
