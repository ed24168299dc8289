// An 8-bit RGB raster image and small drawing helpers, for contact sheets and
// error maps (core/render). No I/O here: see png.h.
//
// Layout: `rgb` is [height, width, 3] uint8, row-major, top row first,
// channels R, G, B; pixel (x, y) starts at rgb[3 * (y * width + x)].
// Coordinates are in pixels, x to the right, y down, (0, 0) the top-left.
//
// Thread-safety: Image is a value type; concurrent reads are safe. The free
// functions write only the image they are given.
#ifndef FACETUNE_CORE_RENDER_IMAGE_H_
#define FACETUNE_CORE_RENDER_IMAGE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace facetune {

struct Rgb {
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;

  friend bool operator==(const Rgb& a, const Rgb& b) {
    return a.r == b.r && a.g == b.g && a.b == b.b;
  }
  friend bool operator!=(const Rgb& a, const Rgb& b) { return !(a == b); }
};

struct Image {
  int width = 0;             // pixels, >= 0
  int height = 0;            // pixels, >= 0
  std::vector<uint8_t> rgb;  // [height, width, 3] uint8

  // Offset of pixel (x, y) in `rgb`; requires Contains(x, y).
  size_t Index(int x, int y) const {
    return 3 * (static_cast<size_t>(y) * static_cast<size_t>(width) +
                static_cast<size_t>(x));
  }
  bool Contains(int x, int y) const {
    return x >= 0 && y >= 0 && x < width && y < height;
  }
  // Requires Contains(x, y).
  Rgb Pixel(int x, int y) const {
    const size_t i = Index(x, y);
    return Rgb{rgb[i], rgb[i + 1], rgb[i + 2]};
  }
  // Requires Contains(x, y).
  void SetPixel(int x, int y, Rgb c) {
    const size_t i = Index(x, y);
    rgb[i] = c.r;
    rgb[i + 1] = c.g;
    rgb[i + 2] = c.b;
  }
  // True when the buffer matches the dimensions (3 * width * height bytes).
  bool IsValid() const {
    return width >= 0 && height >= 0 &&
           rgb.size() ==
               3 * static_cast<size_t>(width) * static_cast<size_t>(height);
  }
};

// A width x height image filled with `color`. Negative sizes become 0.
Image MakeImage(int width, int height, Rgb color = Rgb{0, 0, 0});

// Sets every pixel of `image` to `color`.
void Fill(Image* image, Rgb color);

// Fills the rectangle [x, x + w) x [y, y + h), clipped to the image.
void FillRect(Image* image, int x, int y, int w, int h, Rgb color);

// Copies `src` into `dst` with src's top-left at (x, y) in dst, clipped to
// dst (any part outside is dropped; negative x, y are allowed).
void Blit(const Image& src, int x, int y, Image* dst);

// Same dimensions and bytes.
bool ImagesEqual(const Image& a, const Image& b);

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_IMAGE_H_
