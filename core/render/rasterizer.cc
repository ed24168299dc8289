#include "core/render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "core/render/colormap.h"

namespace facetune {
namespace {

constexpr int kMaxRenderSide = 16384;
constexpr float kPi = 3.14159265358979323846f;

struct Camera {
  Eigen::Matrix3f rotation;  // mesh -> rotated mesh
  Eigen::Vector3f right, up, forward;
  float scale = 1;               // pixels per mesh unit
  Eigen::Vector2f centre{0, 0};  // image-plane point at the image centre
};

bool ValidTriangle(const Mesh& mesh, int64_t f) {
  for (int k = 0; k < 3; ++k) {
    const int32_t v = mesh.triangles(f, k);
    if (v < 0 || v >= mesh.num_vertices()) return false;
  }
  return true;
}

Camera MakeCamera(const Mesh& mesh, const RenderOptions& options) {
  Camera cam;
  cam.rotation =
      (Eigen::AngleAxisf(options.pitch_deg * kPi / 180,
                         Eigen::Vector3f::UnitX()) *
       Eigen::AngleAxisf(options.yaw_deg * kPi / 180, Eigen::Vector3f::UnitY()))
          .toRotationMatrix();
  cam.forward = options.view_dir.normalized();
  if (!cam.forward.allFinite() || cam.forward.norm() < 0.5f) {
    cam.forward = -Eigen::Vector3f::UnitZ();
  }
  const Eigen::Vector3f up_hint = std::abs(cam.forward.y()) > 0.999f
                                      ? Eigen::Vector3f::UnitZ()
                                      : Eigen::Vector3f::UnitY();
  cam.right = cam.forward.cross(up_hint).normalized();
  cam.up = cam.right.cross(cam.forward);

  // Bounds of the framing points on the image plane.
  Eigen::Vector2f lo(std::numeric_limits<float>::max(),
                     std::numeric_limits<float>::max());
  Eigen::Vector2f hi = -lo;
  auto extend = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3f q = cam.rotation * p;
    const Eigen::Vector2f s(cam.right.dot(q), cam.up.dot(q));
    lo = lo.cwiseMin(s);
    hi = hi.cwiseMax(s);
  };
  if (options.framing.has_value() && !options.framing->isEmpty()) {
    for (int c = 0; c < 8; ++c) {
      extend(options.framing->corner(
          static_cast<Eigen::AlignedBox3f::CornerType>(c)));
    }
  } else {
    for (int64_t v = 0; v < mesh.num_vertices(); ++v) {
      const Eigen::Vector3f p = mesh.positions.row(v).transpose();
      if (p.allFinite()) extend(p);
    }
  }
  if (lo.x() > hi.x()) {  // nothing to frame
    lo.setZero();
    hi.setZero();
  }
  const float margin =
      std::clamp(options.margin, 0.0f, 0.49f) *
      static_cast<float>(std::min(options.width, options.height));
  const Eigen::Vector2f extent = hi - lo;
  const float sx = extent.x() > 0 ? (options.width - 2 * margin) / extent.x()
                                  : std::numeric_limits<float>::max();
  const float sy = extent.y() > 0 ? (options.height - 2 * margin) / extent.y()
                                  : std::numeric_limits<float>::max();
  cam.scale = std::min(sx, sy);
  if (cam.scale == std::numeric_limits<float>::max()) cam.scale = 1;
  cam.centre = (lo + hi) / 2;
  return cam;
}

float EdgeFunction(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float px,
                   float py) {
  return (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
}

// Pixel index range [PixelFloor(lo), PixelCeil(hi)] of a span, clamped to
// [0, size - 1] in float first (so huge coordinates cannot overflow int).
int PixelFloor(float v, int size) {
  return static_cast<int>(std::floor(std::clamp(v, 0.0f, size - 1.0f)));
}
int PixelCeil(float v, int size) {
  return static_cast<int>(std::ceil(std::clamp(v, 0.0f, size - 1.0f)));
}

// One render's inputs, as every triangle reads them.
struct Scene {
  const Mesh& mesh;
  const std::vector<Eigen::Vector3f>* vertex_colors;  // null: base_color
  const RenderOptions& options;
  Camera cam;
  // Per vertex: screen x, y (pixels) and depth (larger = farther).
  std::vector<Eigen::Vector3f> screen;
  // Per vertex: its normal in view space.
  std::vector<Eigen::Vector3f> view_normal;
};

// The camera and every vertex projected onto the image.
Scene MakeScene(const Mesh& mesh,
                const std::vector<Eigen::Vector3f>* vertex_colors,
                const RenderOptions& options) {
  Scene scene{mesh, vertex_colors, options, MakeCamera(mesh, options), {}, {}};
  const Camera& cam = scene.cam;
  const Positions normals = VertexNormals(mesh);
  const int width = options.width;
  const int height = options.height;
  const int64_t num_vertices = mesh.num_vertices();
  scene.screen.resize(num_vertices);
  scene.view_normal.resize(num_vertices);
  for (int64_t v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3f q = cam.rotation * mesh.positions.row(v).transpose();
    scene.screen[v] = Eigen::Vector3f(
        width / 2.0f + (cam.right.dot(q) - cam.centre.x()) * cam.scale,
        height / 2.0f - (cam.up.dot(q) - cam.centre.y()) * cam.scale,
        cam.forward.dot(q));
    scene.view_normal[v] = cam.rotation * normals.row(v).transpose();
  }
  return scene;
}

// The colour of a pixel of triangle (i0, i1, i2) at barycentric (b0, b1, b2):
// the interpolated vertex colour (or base_color), shaded by the interpolated
// normal (the face normal where that vanishes) against the view direction.
Rgb ShadePixel(const Scene& scene, int32_t i0, int32_t i1, int32_t i2, float b0,
               float b1, float b2, const Eigen::Vector3f& face_normal) {
  const RenderOptions& options = scene.options;
  const std::vector<Eigen::Vector3f>& view_normal = scene.view_normal;
  Eigen::Vector3f n =
      b0 * view_normal[i0] + b1 * view_normal[i1] + b2 * view_normal[i2];
  const float n_len = n.norm();
  n = n_len > 1e-6f ? Eigen::Vector3f(n / n_len) : face_normal;
  float cosine = std::abs(n.dot(scene.cam.forward));
  if (!std::isfinite(cosine)) cosine = 1;
  const float shade = options.ambient + options.diffuse * cosine;
  const std::vector<Eigen::Vector3f>* vertex_colors = scene.vertex_colors;
  const Eigen::Vector3f color =
      vertex_colors == nullptr ? options.base_color
                               : Eigen::Vector3f(b0 * (*vertex_colors)[i0] +
                                                 b1 * (*vertex_colors)[i1] +
                                                 b2 * (*vertex_colors)[i2]);
  return ToRgb8(color * shade);
}

// Rasterizes triangle f (valid indices) into `image`, keeping the nearest
// surface per pixel in `depth`.
void DrawTriangle(const Scene& scene, int64_t f, std::vector<float>* depth,
                  Image* image) {
  const Mesh& mesh = scene.mesh;
  const Camera& cam = scene.cam;
  const int width = scene.options.width;
  const int height = scene.options.height;
  const int32_t i0 = mesh.triangles(f, 0);
  const int32_t i1 = mesh.triangles(f, 1);
  const int32_t i2 = mesh.triangles(f, 2);
  const Eigen::Vector3f& p0 = scene.screen[i0];
  const Eigen::Vector3f& p1 = scene.screen[i1];
  const Eigen::Vector3f& p2 = scene.screen[i2];
  if (!p0.allFinite() || !p1.allFinite() || !p2.allFinite()) return;
  const float area = EdgeFunction(p0, p1, p2.x(), p2.y());
  if (area == 0) return;
  const float sign = area > 0 ? 1.0f : -1.0f;
  const float inv_area = 1.0f / std::abs(area);
  const int x0 = PixelFloor(std::min({p0.x(), p1.x(), p2.x()}), width);
  const int x1 = PixelCeil(std::max({p0.x(), p1.x(), p2.x()}), width);
  const int y0 = PixelFloor(std::min({p0.y(), p1.y(), p2.y()}), height);
  const int y1 = PixelCeil(std::max({p0.y(), p1.y(), p2.y()}), height);
  // Face normal in view space, for vertices without a usable normal.
  const Eigen::Vector3f face_normal =
      (cam.rotation *
       (mesh.positions.row(i1) - mesh.positions.row(i0)).transpose())
          .cross(cam.rotation *
                 (mesh.positions.row(i2) - mesh.positions.row(i0)).transpose())
          .normalized();
  for (int y = y0; y <= y1; ++y) {
    const float py = y + 0.5f;
    for (int x = x0; x <= x1; ++x) {
      const float px = x + 0.5f;
      const float w0 = sign * EdgeFunction(p1, p2, px, py);
      const float w1 = sign * EdgeFunction(p2, p0, px, py);
      const float w2 = sign * EdgeFunction(p0, p1, px, py);
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const float b0 = w0 * inv_area;
      const float b1 = w1 * inv_area;
      const float b2 = w2 * inv_area;
      const float z = b0 * p0.z() + b1 * p1.z() + b2 * p2.z();
      const size_t pixel = static_cast<size_t>(y) * width + x;
      if (!(z < (*depth)[pixel])) continue;
      (*depth)[pixel] = z;
      image->SetPixel(x, y,
                      ShadePixel(scene, i0, i1, i2, b0, b1, b2, face_normal));
    }
  }
}

}  // namespace

Image RenderMesh(const Mesh& mesh,
                 const std::vector<Eigen::Vector3f>* vertex_colors,
                 const RenderOptions& options) {
  if (options.width < 1 || options.height < 1 ||
      options.width > kMaxRenderSide || options.height > kMaxRenderSide) {
    return Image{};
  }
  Image image = MakeImage(options.width, options.height, options.background);
  if (vertex_colors != nullptr &&
      static_cast<int64_t>(vertex_colors->size()) != mesh.num_vertices()) {
    vertex_colors = nullptr;
  }
  const Scene scene = MakeScene(mesh, vertex_colors, options);
  std::vector<float> depth(static_cast<size_t>(options.width) * options.height,
                           std::numeric_limits<float>::infinity());
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    if (!ValidTriangle(mesh, f)) continue;
    DrawTriangle(scene, f, &depth, &image);
  }
  return image;
}

absl::StatusOr<Image> RenderMeshChecked(
    const Mesh& mesh, const std::vector<Eigen::Vector3f>* vertex_colors,
    const RenderOptions& options) {
  if (options.width < 1 || options.height < 1 ||
      options.width > kMaxRenderSide || options.height > kMaxRenderSide) {
    return absl::InvalidArgumentError(
        absl::StrCat("RenderMesh: size ", options.width, "x", options.height,
                     " not in [1, ", kMaxRenderSide, "]"));
  }
  if (!(options.view_dir.norm() > 0) || !options.view_dir.allFinite()) {
    return absl::InvalidArgumentError("RenderMesh: view_dir must be nonzero");
  }
  if (vertex_colors != nullptr &&
      static_cast<int64_t>(vertex_colors->size()) != mesh.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat("RenderMesh: ", vertex_colors->size(),
                     " vertex colours for ", mesh.num_vertices(), " vertices"));
  }
  if (!mesh.positions.allFinite()) {
    return absl::InvalidArgumentError("RenderMesh: non-finite position");
  }
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    if (!ValidTriangle(mesh, f)) {
      return absl::InvalidArgumentError(
          absl::StrCat("RenderMesh: triangle ", f, " has an index outside [0, ",
                       mesh.num_vertices(), ")"));
    }
  }
  return RenderMesh(mesh, vertex_colors, options);
}

}  // namespace facetune
