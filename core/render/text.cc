#include "core/render/text.h"

#include <algorithm>
#include <cstdint>

namespace facetune {
namespace {

constexpr int kGlyphWidth = 5;
constexpr int kGlyphHeight = 7;

struct Glyph {
  char c;
  const char* rows[kGlyphHeight];
};

constexpr Glyph kFont[] = {
#include "core/render/text_font.inc"
};

constexpr Glyph kMissing = {
    '\0', {"#####", "#...#", "#...#", "#...#", "#...#", "#...#", "#####"}};

const Glyph& FindGlyph(char c) {
  for (const Glyph& g : kFont) {
    if (g.c == c) return g;
  }
  return kMissing;
}

}  // namespace

void DrawText(Image* image, int x, int y, const std::string& text, int scale,
              Rgb color) {
  scale = std::max(scale, 1);
  int pen_x = x;
  int pen_y = y;
  for (const char c : text) {
    if (c == '\n') {
      pen_x = x;
      pen_y += kGlyphAdvanceY * scale;
      continue;
    }
    const Glyph& glyph = FindGlyph(c);
    for (int row = 0; row < kGlyphHeight; ++row) {
      for (int col = 0; col < kGlyphWidth; ++col) {
        if (glyph.rows[row][col] != '#') continue;
        FillRect(image, pen_x + col * scale, pen_y + row * scale, scale, scale,
                 color);
      }
    }
    pen_x += kGlyphAdvanceX * scale;
  }
}

int TextWidth(const std::string& text, int scale) {
  scale = std::max(scale, 1);
  int widest = 0;
  int current = 0;
  for (const char c : text) {
    if (c == '\n') {
      current = 0;
    } else {
      widest = std::max(widest, ++current);
    }
  }
  return widest == 0 ? 0 : (widest * kGlyphAdvanceX - 1) * scale;
}

int TextHeight(const std::string& text, int scale) {
  scale = std::max(scale, 1);
  if (text.empty()) return 0;
  const int lines =
      1 + static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  return (lines * kGlyphAdvanceY - 1) * scale;
}

}  // namespace facetune
