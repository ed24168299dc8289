#include "core/mesh/openmesh_io.h"

#include <Eigen/Geometry>
#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/exporter/BaseExporter.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/IO/reader/OBJReader.hh>
#include <OpenMesh/Core/IO/reader/OFFReader.hh>
#include <OpenMesh/Core/IO/reader/PLYReader.hh>
#include <OpenMesh/Core/IO/reader/STLReader.hh>
#include <OpenMesh/Core/IO/writer/OBJWriter.hh>
#include <OpenMesh/Core/IO/writer/OFFWriter.hh>
#include <OpenMesh/Core/IO/writer/PLYWriter.hh>
#include <OpenMesh/Core/IO/writer/STLWriter.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <limits>
#include <mutex>
#include <new>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/file.h"

namespace facetune {
namespace {

namespace omio = OpenMesh::IO;
using OpenMesh::EdgeHandle;
using OpenMesh::FaceHandle;
using OpenMesh::HalfedgeHandle;
using OpenMesh::Vec2f;
using OpenMesh::Vec3d;
using OpenMesh::Vec3f;
using OpenMesh::Vec3uc;
using OpenMesh::Vec3ui;
using OpenMesh::Vec4f;
using OpenMesh::Vec4uc;
using OpenMesh::Vec4ui;
using OpenMesh::VertexHandle;
using StatusInfo = OpenMesh::Attributes::StatusInfo;

// Collects what a reader emits, in order, without building a halfedge mesh.
class PlainImporter : public omio::BaseImporter {
 public:
  VertexHandle add_vertex(const Vec3f& p) override {
    xyz_.insert(xyz_.end(), {p[0], p[1], p[2]});
    return VertexHandle(static_cast<int>(xyz_.size() / 3 - 1));
  }
  VertexHandle add_vertex(const Vec3d& p) override {
    return add_vertex(Vec3f(static_cast<float>(p[0]), static_cast<float>(p[1]),
                            static_cast<float>(p[2])));
  }
  VertexHandle add_vertex() override { return add_vertex(Vec3f(0, 0, 0)); }
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override {
    return HalfedgeHandle();
  }
  FaceHandle add_face(const VHandles& v) override {
    if (v.size() < 3) {
      ++short_faces_;
      return FaceHandle();
    }
    const int first = static_cast<int>(tri_.size() / 3);
    for (size_t k = 1; k + 1 < v.size(); ++k) {  // fan: (0,k,k+1)
      tri_.insert(tri_.end(), {v[0].idx(), v[k].idx(), v[k + 1].idx()});
    }
    ++num_polygons_;
    return FaceHandle(first);
  }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle, VertexHandle,
                          const std::vector<Vec2f>&) override {}
  void add_face_texcoords(FaceHandle, VertexHandle,
                          const std::vector<Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_point(VertexHandle vh, const Vec3f& p) override {
    const size_t i = static_cast<size_t>(vh.idx());
    if (vh.is_valid() && 3 * i + 2 < xyz_.size()) {
      xyz_[3 * i] = p[0];
      xyz_[3 * i + 1] = p[1];
      xyz_[3 * i + 2] = p[2];
    }
  }
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const Vec3f&) override {}
  void set_normal(VertexHandle, const Vec3d&) override {}
  void set_color(VertexHandle, const Vec3uc&) override {}
  void set_color(VertexHandle, const Vec4uc&) override {}
  void set_color(VertexHandle, const Vec3f&) override {}
  void set_color(VertexHandle, const Vec4f&) override {}
  void set_texcoord(VertexHandle, const Vec2f&) override {}
  void set_status(VertexHandle, const StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const Vec2f&) override {}
  void set_texcoord(VertexHandle, const Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const Vec3f&) override {}
  void set_status(HalfedgeHandle, const StatusInfo&) override {}
  void set_color(EdgeHandle, const Vec3uc&) override {}
  void set_color(EdgeHandle, const Vec4uc&) override {}
  void set_color(EdgeHandle, const Vec3f&) override {}
  void set_color(EdgeHandle, const Vec4f&) override {}
  void set_status(EdgeHandle, const StatusInfo&) override {}
  void set_normal(FaceHandle, const Vec3f&) override {}
  void set_normal(FaceHandle, const Vec3d&) override {}
  void set_color(FaceHandle, const Vec3uc&) override {}
  void set_color(FaceHandle, const Vec4uc&) override {}
  void set_color(FaceHandle, const Vec3f&) override {}
  void set_color(FaceHandle, const Vec4f&) override {}
  void set_status(FaceHandle, const StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
  // Header counts are untrusted: do not pre-allocate from them.
  void reserve(unsigned int, unsigned int, unsigned int) override {}
  size_t n_vertices() const override { return xyz_.size() / 3; }
  size_t n_faces() const override { return tri_.size() / 3; }
  size_t n_edges() const override { return 0; }

  int64_t short_faces() const { return short_faces_; }
  Mesh TakeMesh() {
    Mesh m;
    m.positions = Eigen::Map<const Positions>(
        xyz_.data(), static_cast<int64_t>(xyz_.size() / 3), 3);
    m.triangles = Eigen::Map<const Triangles>(
        tri_.data(), static_cast<int64_t>(tri_.size() / 3), 3);
    return m;
  }

 private:
  std::vector<float> xyz_;
  std::vector<int32_t> tri_;
  int64_t num_polygons_ = 0;
  int64_t short_faces_ = 0;
};

// Presents a facetune::Mesh to OpenMesh's writers: positions and faces only.
class PlainExporter : public omio::BaseExporter {
 public:
  explicit PlainExporter(const Mesh& mesh) : mesh_(mesh) {}

  Vec3f point(VertexHandle vh) const override {
    const auto r = mesh_.positions.row(vh.idx());
    return Vec3f(r[0], r[1], r[2]);
  }
  Vec3d pointd(VertexHandle vh) const override { return Vec3d(point(vh)); }
  bool is_point_double() const override { return false; }
  Vec3f normal(VertexHandle) const override { return Vec3f(0, 0, 0); }
  Vec3d normald(VertexHandle) const override { return Vec3d(0, 0, 0); }
  bool is_normal_double() const override { return false; }
  Vec3uc color(VertexHandle) const override { return Vec3uc(0, 0, 0); }
  Vec4uc colorA(VertexHandle) const override { return Vec4uc(0, 0, 0, 0); }
  Vec3ui colori(VertexHandle) const override { return Vec3ui(0, 0, 0); }
  Vec4ui colorAi(VertexHandle) const override { return Vec4ui(0, 0, 0, 0); }
  Vec3f colorf(VertexHandle) const override { return Vec3f(0, 0, 0); }
  Vec4f colorAf(VertexHandle) const override { return Vec4f(0, 0, 0, 0); }
  Vec2f texcoord(VertexHandle) const override { return Vec2f(0, 0); }
  Vec2f texcoord(HalfedgeHandle) const override { return Vec2f(0, 0); }
  StatusInfo status(VertexHandle) const override { return StatusInfo(); }
  unsigned int get_vhandles(FaceHandle fh,
                            std::vector<VertexHandle>& v) const override {
    v.clear();
    for (int k = 0; k < 3; ++k) {
      v.emplace_back(mesh_.triangles(fh.idx(), k));
    }
    return 3;
  }
  HalfedgeHandle getHeh(FaceHandle, VertexHandle) const override {
    return HalfedgeHandle();
  }
  unsigned int get_face_texcoords(std::vector<Vec2f>&) const override {
    return 0;
  }
  Vec3f normal(FaceHandle fh) const override {
    const auto a = mesh_.positions.row(mesh_.triangles(fh.idx(), 0));
    const auto b = mesh_.positions.row(mesh_.triangles(fh.idx(), 1));
    const auto c = mesh_.positions.row(mesh_.triangles(fh.idx(), 2));
    Eigen::RowVector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    if (len > 0) n /= len;
    return Vec3f(n[0], n[1], n[2]);
  }
  Vec3d normald(FaceHandle fh) const override { return Vec3d(normal(fh)); }
  Vec3uc color(FaceHandle) const override { return Vec3uc(0, 0, 0); }
  Vec4uc colorA(FaceHandle) const override { return Vec4uc(0, 0, 0, 0); }
  Vec3ui colori(FaceHandle) const override { return Vec3ui(0, 0, 0); }
  Vec4ui colorAi(FaceHandle) const override { return Vec4ui(0, 0, 0, 0); }
  Vec3f colorf(FaceHandle) const override { return Vec3f(0, 0, 0); }
  Vec4f colorAf(FaceHandle) const override { return Vec4f(0, 0, 0, 0); }
  StatusInfo status(FaceHandle) const override { return StatusInfo(); }
  Vec3uc color(EdgeHandle) const override { return Vec3uc(0, 0, 0); }
  Vec4uc colorA(EdgeHandle) const override { return Vec4uc(0, 0, 0, 0); }
  Vec3ui colori(EdgeHandle) const override { return Vec3ui(0, 0, 0); }
  Vec4ui colorAi(EdgeHandle) const override { return Vec4ui(0, 0, 0, 0); }
  Vec3f colorf(EdgeHandle) const override { return Vec3f(0, 0, 0); }
  Vec4f colorAf(EdgeHandle) const override { return Vec4f(0, 0, 0, 0); }
  StatusInfo status(EdgeHandle) const override { return StatusInfo(); }
  int get_halfedge_id(VertexHandle) override { return -1; }
  int get_halfedge_id(FaceHandle) override { return -1; }
  int get_next_halfedge_id(HalfedgeHandle) override { return -1; }
  int get_to_vertex_id(HalfedgeHandle) override { return -1; }
  int get_face_id(HalfedgeHandle) override { return -1; }
  StatusInfo status(HalfedgeHandle) const override { return StatusInfo(); }
  size_t n_vertices() const override {
    return static_cast<size_t>(mesh_.num_vertices());
  }
  size_t n_faces() const override {
    return static_cast<size_t>(mesh_.num_faces());
  }
  size_t n_edges() const override { return 0; }
  bool is_triangle_mesh() const override { return true; }
  // OpenMesh 9's PLY writer walks the kernel's custom properties
  // unconditionally; an empty kernel has none.
  const OpenMesh::BaseKernel* kernel() override { return &kernel_; }

 private:
  const Mesh& mesh_;
  OpenMesh::BaseKernel kernel_;
};

}  // namespace

// OpenMesh's readers and writers are process-wide singletons that keep
// per-file state in members (the PLY reader's property list, found by ASan as
// a heap-use-after-free when two threads read PLY files at once), so every
// call into them is serialized. facetune's own OBJ reader and the Draco codec
// run in parallel.
namespace {
std::mutex& OpenMeshMutex() {
  static std::mutex* mu = new std::mutex;
  return *mu;
}
}  // namespace

absl::StatusOr<Mesh> ReadWithOpenMesh(const std::string& path) {
  PlainImporter importer;
  omio::Options opt;  // positions and faces only
  bool ok = false;
  std::lock_guard<std::mutex> lock(OpenMeshMutex());
  try {
    ok = omio::IOManager().read(path, importer, opt);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(
        absl::StrCat("out of memory while reading ", path));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot parse ", path, ": ", e.what()));
  }
  if (!ok) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cannot parse ", path,
        ": OpenMesh's reader rejected it (see its message above)"));
  }
  if (importer.short_faces() > 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot parse ", path, ": ", importer.short_faces(),
                     " face(s) with fewer than 3 vertices"));
  }
  return importer.TakeMesh();
}

void QuietOpenMeshInfoLog() { omlog().disable(); }

absl::Status WriteWithOpenMesh(const std::string& path, const Mesh& mesh,
                               bool binary, int precision) {
  PlainExporter exporter(mesh);
  omio::Options opt;
  const std::string ext = LowerExtension(path);
  if (binary && (ext == "ply" || ext == "stl")) opt += omio::Options::Binary;
  bool ok = false;
  std::lock_guard<std::mutex> lock(OpenMeshMutex());
  try {
    ok = omio::IOManager().write(path, exporter, opt, precision);
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("cannot write ", path, ": ", e.what()));
  }
  if (!ok) {
    return absl::UnavailableError(
        absl::StrCat("OpenMesh could not write ", path));
  }
  return absl::OkStatus();
}

}  // namespace facetune
