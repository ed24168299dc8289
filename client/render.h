// `facetune render MESH... -o OUT.png`: pictures of mesh files, no server.
//
// Every input is rendered with core/render's rasterizer (orthographic,
// headlight shading, `yaw_deg` about +y then `pitch_deg` about +x) into a
// `tile` x `tile` image, and the tiles go into one contact sheet with a label
// under each (core/render/contact_sheet.h), written as PNG. By default every
// tile is framed by the union of all inputs' bounding boxes, so that tiles
// of one face with different expressions share one scale and position.
//
// With `reference`, each vertex is coloured by its distance (mesh units, mm
// for ICT faces) to the same vertex of the reference mesh, through the Turbo
// map over [0, max_mm], and a colour bar is added under the sheet: with a
// neutral face as reference this shows where an expression moved the face.
// Inputs and reference must then have the same vertex count.
//
// Errors (InvalidArgument unless the file layer says otherwise, each naming
// the file): no inputs, an output not ending in .png, labels whose count is
// not the inputs', an unreadable mesh, a vertex count differing from the
// reference's, a tile size outside [16, 4096].
#ifndef FACETUNE_CLIENT_RENDER_H_
#define FACETUNE_CLIENT_RENDER_H_

#include <ostream>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/render/image.h"

namespace facetune {

struct RenderCommand {
  std::vector<std::string> inputs;  // mesh files, any supported extension
  std::string output;               // .png
  std::vector<std::string> labels;  // one per input; empty: the file stems
  int columns = 5;                  // tiles per row (< 1: one row)
  int tile = 256;                   // pixels, width and height of a tile
  float yaw_deg = 20;               // rotation about +y (see rasterizer.h)
  float pitch_deg = 0;              // then about +x
  bool shared_framing = true;       // one framing box for every tile
  std::string reference;            // mesh file: colour by distance to it
  float max_mm = 8;                 // top of the colour scale
  bool verbose = true;              // a summary line on `out`
};

// The sheet RunRender writes, without writing it.
absl::StatusOr<Image> RenderMeshFiles(const RenderCommand& command);

// RenderMeshFiles, then WritePng(command.output) (atomic).
absl::Status RunRender(const RenderCommand& command, std::ostream& out);

}  // namespace facetune

#endif  // FACETUNE_CLIENT_RENDER_H_
