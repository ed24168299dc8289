// A contact sheet: tiles in a grid, each with a text label centred under it
// (like the comparison figures of the FaceTuneGAN paper).
//
// Layout: cells are cell_w = max tile width wide and cell_h = max tile height
// + label_h tall, where label_h = padding + 7 * label_scale when any label is
// non-empty, else 0. With c = min(columns, tiles) columns (columns < 1 means
// one row) and r = ceil(tiles / c) rows, the sheet is
//   width  = c * cell_w + (c + 1) * padding
//   height = r * cell_h + (r + 1) * padding.
// Tile i goes to row i / c, column i % c, centred horizontally in its cell
// and top-aligned; its label (labels[i], if there) is centred under the
// cell's tile area and clipped to the sheet. An empty `tiles` gives a 0 x 0
// image. Tiles must be valid images (Image::IsValid()); invalid ones are left
// blank.
//
// Thread-safety: reentrant.
#ifndef FACETUNE_CORE_RENDER_CONTACT_SHEET_H_
#define FACETUNE_CORE_RENDER_CONTACT_SHEET_H_

#include <string>
#include <vector>

#include "core/render/image.h"

namespace facetune {

struct ContactSheetOptions {
  int padding = 8;      // pixels between cells and around the sheet
  int label_scale = 2;  // font scale of the labels (text.h)
  Rgb background{255, 255, 255};
  Rgb text_color{0, 0, 0};
};

Image ContactSheet(const std::vector<Image>& tiles,
                   const std::vector<std::string>& labels, int columns,
                   const ContactSheetOptions& options);

// With default ContactSheetOptions.
Image ContactSheet(const std::vector<Image>& tiles,
                   const std::vector<std::string>& labels, int columns);

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_CONTACT_SHEET_H_
