#include "core/render/contact_sheet.h"

#include <algorithm>

#include "core/render/text.h"

namespace facetune {

Image ContactSheet(const std::vector<Image>& tiles,
                   const std::vector<std::string>& labels, int columns,
                   const ContactSheetOptions& options) {
  const int n = static_cast<int>(tiles.size());
  if (n == 0) return Image{};
  const int padding = std::max(options.padding, 0);
  const int scale = std::max(options.label_scale, 1);
  const int cols = columns < 1 ? n : std::min(columns, n);
  const int rows = (n + cols - 1) / cols;
  int tile_w = 0;
  int tile_h = 0;
  for (const Image& tile : tiles) {
    tile_w = std::max(tile_w, tile.width);
    tile_h = std::max(tile_h, tile.height);
  }
  const bool any_label =
      std::any_of(labels.begin(), labels.end(),
                  [](const std::string& s) { return !s.empty(); });
  const int label_h = any_label ? padding + 7 * scale : 0;
  const int cell_w = tile_w;
  const int cell_h = tile_h + label_h;
  Image sheet =
      MakeImage(cols * cell_w + (cols + 1) * padding,
                rows * cell_h + (rows + 1) * padding, options.background);
  for (int i = 0; i < n; ++i) {
    const int cell_x = padding + (i % cols) * (cell_w + padding);
    const int cell_y = padding + (i / cols) * (cell_h + padding);
    const Image& tile = tiles[i];
    if (tile.IsValid()) {
      Blit(tile, cell_x + (cell_w - tile.width) / 2, cell_y, &sheet);
    }
    if (i < static_cast<int>(labels.size()) && !labels[i].empty()) {
      const int text_w = TextWidth(labels[i], scale);
      DrawText(&sheet, cell_x + (cell_w - text_w) / 2,
               cell_y + tile_h + padding, labels[i], scale, options.text_color);
    }
  }
  return sheet;
}

Image ContactSheet(const std::vector<Image>& tiles,
                   const std::vector<std::string>& labels, int columns) {
  return ContactSheet(tiles, labels, columns, ContactSheetOptions{});
}

}  // namespace facetune
