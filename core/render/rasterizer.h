// A small deterministic software rasterizer for looking at face meshes:
// orthographic projection fitted to the mesh, z-buffer, per-pixel barycentric
// interpolation of vertex colours and normals, two-sided Lambert shading from
// a headlight (a light at the camera). Single-threaded; the same inputs give
// the same bytes on every run.
//
// Camera: the mesh is first rotated by `yaw_deg` about +y (positive yaw turns
// the face's +z towards +x, showing more of its -x side), then by
// `pitch_deg` about +x (positive tilts its +z towards -y, showing more of the
// top of the head), then viewed along `view_dir`. The image's up is +y
// projected on the image plane (+z if view_dir is parallel to y); its right
// is view_dir x up. Orthographic: the projection is fitted so that the
// framing box (the bounding box of the rotated mesh, or of the rotated
// corners of `framing` if set) fills the image minus `margin`, one scale for
// both axes, centred. The rotation centre is irrelevant, since the fit is
// done after rotating.
//
// Thread-safety: reentrant.
#ifndef FACETUNE_CORE_RENDER_RASTERIZER_H_
#define FACETUNE_CORE_RENDER_RASTERIZER_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"
#include "core/render/image.h"

namespace facetune {

struct RenderOptions {
  int width = 512;   // pixels
  int height = 512;  // pixels
  // Direction the camera looks along, in mesh coordinates (need not be unit
  // length). Default: camera on +z looking toward -z, i.e. at the front of an
  // ICT face.
  Eigen::Vector3f view_dir{0.0f, 0.0f, -1.0f};
  float yaw_deg = 0;    // degrees, rotation of the mesh about +y (see above)
  float pitch_deg = 0;  // degrees, rotation of the mesh about +x after yaw
  // Fraction of the smaller image side left empty around the framing box.
  float margin = 0.05f;
  // If set, the projection is fitted to this box (in mesh coordinates,
  // before rotation) instead of the mesh's own bounds, so that renders of
  // different meshes (neutral vs expression) share one scale and position.
  std::optional<Eigen::AlignedBox3f> framing;
  Rgb background{255, 255, 255};
  // Vertex colour used when no colours are given, RGB in [0, 1].
  Eigen::Vector3f base_color{0.75f, 0.75f, 0.75f};
  float ambient = 0.25f;  // shade = ambient + diffuse * |cos(normal, view)|
  float diffuse = 0.75f;
};

// Renders `mesh`. `vertex_colors` (nullable: then options.base_color
// everywhere) holds one RGB colour in [0, 1] per vertex, and is not retained.
// Never fails: triangles with an index outside [0, V) or a non-finite
// vertex are skipped, non-finite vertices are left out of the fitted bounds,
// vertex colours whose count is not num_vertices() are ignored (base
// colour), width/height < 1 give an empty image. Use RenderMeshChecked to get
// those as errors instead. Faces are shaded from both sides.
Image RenderMesh(const Mesh& mesh,
                 const std::vector<Eigen::Vector3f>* vertex_colors,
                 const RenderOptions& options = {});

// Like RenderMesh but InvalidArgument for: width or height outside
// [1, 16384], a zero view_dir, vertex_colors of the wrong size, a triangle
// index out of range, a non-finite position.
absl::StatusOr<Image> RenderMeshChecked(
    const Mesh& mesh, const std::vector<Eigen::Vector3f>* vertex_colors,
    const RenderOptions& options = {});

}  // namespace facetune

#endif  // FACETUNE_CORE_RENDER_RASTERIZER_H_
