// Scalar-to-colour maps for per-vertex error maps, and a labelled colour bar.
//
// Colours are Eigen::Vector3f RGB in [0, 1] (what RenderMesh takes as vertex
// colours); ToRgb8 converts one to 8-bit.
//
// Maps: kTurbo (Google's "Turbo", dark blue -> cyan -> yellow -> dark red,
// through its published polynomial approximation) and kViridis (matplotlib's,
// dark purple -> green -> yellow, polynomial approximation). Both are smooth
// and deterministic; they are approximations within ~0.02 of the tables.
//
// Thread-safety: reentrant.
#ifndef FACETUNE_CORE_RENDER_COLORMAP_H_
#define FACETUNE_CORE_RENDER_COLORMAP_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/render/image.h"

namespace facetune {

enum class Colormap { kTurbo, kViridis };

// Colour for values that are NaN: magenta (1, 0, 1), so holes in data stand
// out.
Eigen::Vector3f NanColor();

// The map at t in [0, 1]; t outside is clamped, NaN maps to NanColor().
Eigen::Vector3f MapColor(float t, Colormap map = Colormap::kTurbo);

// `value` in [0, max_value] mapped to [0, 1] then through the map; values
// above max_value clamp to the top colour, below 0 to the bottom one, +inf to
// the top, NaN to NanColor(). With max_value <= 0 or NaN, values > 0 map to
// the top colour and values <= 0 to the bottom one.
Eigen::Vector3f ScalarColor(float value, float max_value,
                            Colormap map = Colormap::kTurbo);

// One colour per vertex for an error map: ScalarColor(e, max_mm) of each
// per-vertex error (millimetres). Output size = input size.
std::vector<Eigen::Vector3f> ErrorColors(
    const std::vector<float>& per_vertex_error_mm, float max_mm,
    Colormap map = Colormap::kTurbo);

// Rounds a [0, 1] colour (clamped) to 8 bits per channel.
Rgb ToRgb8(const Eigen::Vector3f& color);

struct ColorBarOptions {
  int width = 256;      // pixels, whole image
  int bar_height = 16;  // pixels, the gradient strip
  int text_scale = 2;   // font scale of the labels (text.h)
  int margin = 6;       // pixels around the strip and between strip and text
  float min_value = 0;  // label at the left end
  float max_value = 1;  // label at the right end
  std::string unit = "mm";  // appended to both labels ("" for none)
  int decimals = 1;         // digits after the point in the labels
  Colormap map = Colormap::kTurbo;
  Rgb background{255, 255, 255};
  Rgb text_color{0, 0, 0};
};

// A horizontal colour bar: the gradient from the map's bottom (left) to its
// top (right), with "min unit" under the left end and "max unit" under the
// right end. Height = 3 * margin + bar_height + 7 * text_scale.
Image ColorBar(const ColorBarOptions& options);

// `image` with a default colour bar from 0 to max_mm (at most 512 pixels
// wide) centred under it, on white.
Image WithColorBar(const Image& image, float max_mm);

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_COLORMAP_H_
