// A tiny built-in bitmap font (5x7 glyphs in 6x8 cells) for labels on images.
//
// Covered: ASCII space, digits, A-Z, a-z and . , _ - + = : ; / \ % ( ) [ ]
// # ' " ! ? < > * & @ |. Any other byte is drawn as a hollow box, so a
// missing glyph is visible rather than silently dropped. '\n' starts a new
// line (kGlyphAdvanceY * scale below the previous one).
//
// Thread-safety: reentrant (the font is a constant table).
#ifndef FACETUNE_CORE_RENDER_TEXT_H_
#define FACETUNE_CORE_RENDER_TEXT_H_

#include <string>

#include "core/render/image.h"

namespace facetune {

// Cell size of one glyph at scale 1, in pixels (glyph 5x7 plus spacing).
inline constexpr int kGlyphAdvanceX = 6;
inline constexpr int kGlyphAdvanceY = 8;

// Draws `text` with its first glyph's top-left at (x, y); every font pixel
// becomes a scale x scale square of `color` (scale < 1 is treated as 1).
// Only glyph pixels are written (no background box); drawing is clipped to
// the image.
void DrawText(Image* image, int x, int y, const std::string& text, int scale,
              Rgb color);

// Size in pixels of `text` drawn at `scale`: the widest line's
// kGlyphAdvanceX * scale * chars minus the trailing spacing, and lines *
// kGlyphAdvanceY * scale minus the trailing spacing. 0 x 0 for "".
int TextWidth(const std::string& text, int scale);
int TextHeight(const std::string& text, int scale);

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_TEXT_H_
