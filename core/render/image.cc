#include "core/render/image.h"

#include <algorithm>
#include <cstring>

namespace facetune {

Image MakeImage(int width, int height, Rgb color) {
  Image image;
  image.width = std::max(width, 0);
  image.height = std::max(height, 0);
  image.rgb.resize(3 * static_cast<size_t>(image.width) *
                   static_cast<size_t>(image.height));
  Fill(&image, color);
  return image;
}

void Fill(Image* image, Rgb color) {
  for (size_t i = 0; i + 2 < image->rgb.size(); i += 3) {
    image->rgb[i] = color.r;
    image->rgb[i + 1] = color.g;
    image->rgb[i + 2] = color.b;
  }
}

void FillRect(Image* image, int x, int y, int w, int h, Rgb color) {
  const int x0 = std::max(x, 0);
  const int y0 = std::max(y, 0);
  const int x1 = std::min<int64_t>(int64_t{x} + w, image->width);
  const int y1 = std::min<int64_t>(int64_t{y} + h, image->height);
  for (int yy = y0; yy < y1; ++yy) {
    for (int xx = x0; xx < x1; ++xx) image->SetPixel(xx, yy, color);
  }
}

void Blit(const Image& src, int x, int y, Image* dst) {
  const int x0 = std::max(x, 0);
  const int y0 = std::max(y, 0);
  const int x1 = std::min<int64_t>(int64_t{x} + src.width, dst->width);
  const int y1 = std::min<int64_t>(int64_t{y} + src.height, dst->height);
  if (x0 >= x1 || y0 >= y1) return;
  const size_t row_bytes = 3 * static_cast<size_t>(x1 - x0);
  for (int yy = y0; yy < y1; ++yy) {
    std::memcpy(&dst->rgb[dst->Index(x0, yy)],
                &src.rgb[src.Index(x0 - x, yy - y)], row_bytes);
  }
}

bool ImagesEqual(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.rgb == b.rgb;
}

}  // namespace facetune
