#include "core/mesh/gltf_rig.h"

// tinygltf is built without image support here: rigs carry no textures.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/gltf_meshopt.h"
#include "core/mesh/uv_seams.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

constexpr double kMetresPerMm = 1e-3;
constexpr float kInt16Max = 32767.0f;
constexpr char kQuantization[] = "KHR_mesh_quantization";

// How a VEC3 attribute is stored.
enum class Storage { kFloat, kInt16 };

// [V, 3] values in the accessor's space (metres, or the node's frame in
// [-1, 1] for quantized positions, or unit-range normals).
using Values = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

int16_t ToInt16(float v) {
  return static_cast<int16_t>(
      std::lround(std::clamp(v, -1.0f, 1.0f) * kInt16Max));
}

// The model being written: one buffer, views appended at 4-byte offsets.
class GlbBuilder {
 public:
  GlbBuilder() {
    model_.asset.version = "2.0";
    model_.asset.generator = "facetune";
    model_.buffers.emplace_back();
  }
  tinygltf::Model& model() { return model_; }

  int AddView(const std::vector<unsigned char>& bytes, int target, int stride) {
    std::vector<unsigned char>& data = model_.buffers[0].data;
    data.resize((data.size() + 3) / 4 * 4, 0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = data.size();
    view.byteLength = bytes.size();
    view.target = target;
    view.byteStride = stride;
    data.insert(data.end(), bytes.begin(), bytes.end());
    model_.bufferViews.push_back(view);
    return static_cast<int>(model_.bufferViews.size()) - 1;
  }

  int AddAccessor(tinygltf::Accessor a) {
    model_.accessors.push_back(std::move(a));
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  // A VEC3 attribute of `values`, dense or (when `sparse` and smaller)
  // sparse over its non-zero rows; `bounds` sets min and max (POSITION).
  int AddVec3(const Values& values, Storage storage, bool sparse, bool bounds) {
    const int64_t v = values.rows();
    std::vector<int64_t> rows;
    for (int64_t i = 0; i < v; ++i) {
      if (!Stored(values.row(i), storage).isZero(0)) rows.push_back(i);
    }
    const size_t index_bytes = v <= 65535 ? 2 : 4;
    const size_t value_bytes = storage == Storage::kFloat ? 12 : 6;
    const size_t dense_bytes = static_cast<size_t>(v) * Stride(storage);
    tinygltf::Accessor a;
    a.componentType = storage == Storage::kFloat
                          ? TINYGLTF_COMPONENT_TYPE_FLOAT
                          : TINYGLTF_COMPONENT_TYPE_SHORT;
    a.normalized = storage == Storage::kInt16;
    a.type = TINYGLTF_TYPE_VEC3;
    a.count = static_cast<size_t>(v);
    if (bounds) SetBounds(values, storage, rows, a);
    if (rows.empty()) return AddAccessor(std::move(a));  // all zeros
    if (sparse && rows.size() * (index_bytes + value_bytes) < dense_bytes) {
      std::vector<unsigned char> indices, packed;
      for (const int64_t r : rows) {
        AppendIndex(r, index_bytes, indices);
        AppendValue(values.row(r), storage, /*pad=*/false, packed);
      }
      a.bufferView = -1;
      a.sparse.isSparse = true;
      a.sparse.count = static_cast<int>(rows.size());
      // tinygltf leaves the sparse offsets uninitialized.
      a.sparse.indices.byteOffset = 0;
      a.sparse.values.byteOffset = 0;
      a.sparse.indices.bufferView = AddView(indices, 0, 0);
      a.sparse.indices.componentType =
          index_bytes == 2 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                           : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
      a.sparse.values.bufferView = AddView(packed, 0, 0);
      return AddAccessor(std::move(a));
    }
    std::vector<unsigned char> dense;
    dense.reserve(dense_bytes);
    for (int64_t i = 0; i < v; ++i) {
      AppendValue(values.row(i), storage, storage == Storage::kInt16, dense);
    }
    a.bufferView = AddView(dense, TINYGLTF_TARGET_ARRAY_BUFFER,
                           storage == Storage::kInt16 ? 8 : 0);
    return AddAccessor(std::move(a));
  }

  // TEXCOORD_0 of `uvs` ([V', 2], OBJ's convention), dense float32 with v
  // flipped to glTF's (origin at the image's top left).
  int AddTexcoords(
      const Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor>& uvs) {
    std::vector<unsigned char> bytes(static_cast<size_t>(uvs.rows()) * 8);
    for (int64_t i = 0; i < uvs.rows(); ++i) {
      const float uv[2] = {uvs(i, 0), 1.0f - uvs(i, 1)};
      std::memcpy(bytes.data() + i * 8, uv, 8);
    }
    tinygltf::Accessor a;
    a.bufferView = AddView(bytes, TINYGLTF_TARGET_ARRAY_BUFFER, 0);
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.type = TINYGLTF_TYPE_VEC2;
    a.count = static_cast<size_t>(uvs.rows());
    return AddAccessor(std::move(a));
  }

 private:
  // Vertex attribute elements start at multiples of 4 bytes: int16 VEC3 is
  // padded to 8.
  static size_t Stride(Storage s) { return s == Storage::kFloat ? 12 : 8; }

  // The row as a reader gets it back.
  static Eigen::RowVector3f Stored(const Eigen::RowVector3f& r, Storage s) {
    if (s == Storage::kFloat) return r;
    Eigen::RowVector3f q;
    for (int k = 0; k < 3; ++k) q[k] = ToInt16(r[k]) / kInt16Max;
    return q;
  }

  static void SetBounds(const Values& values, Storage storage,
                        const std::vector<int64_t>& rows,
                        tinygltf::Accessor& a) {
    // Rows not listed are stored as zeros.
    Eigen::RowVector3f lo = Eigen::RowVector3f::Constant(INFINITY);
    Eigen::RowVector3f hi = -lo;
    if (rows.size() < static_cast<size_t>(values.rows())) {
      lo = lo.cwiseMin(Eigen::RowVector3f::Zero());
      hi = hi.cwiseMax(Eigen::RowVector3f::Zero());
    }
    for (const int64_t r : rows) {
      const Eigen::RowVector3f s = Stored(values.row(r), storage);
      lo = lo.cwiseMin(s);
      hi = hi.cwiseMax(s);
    }
    // Normalized accessors state their bounds as the stored integers.
    a.minValues.clear();
    a.maxValues.clear();
    for (int k = 0; k < 3; ++k) {
      const bool ints = storage == Storage::kInt16;
      a.minValues.push_back(ints ? std::lround(lo[k] * kInt16Max) : lo[k]);
      a.maxValues.push_back(ints ? std::lround(hi[k] * kInt16Max) : hi[k]);
    }
  }

  static void AppendIndex(int64_t i, size_t bytes,
                          std::vector<unsigned char>& out) {
    const uint32_t v = static_cast<uint32_t>(i);
    for (size_t b = 0; b < bytes; ++b) out.push_back((v >> (8 * b)) & 0xff);
  }

  static void AppendValue(const Eigen::RowVector3f& r, Storage s, bool pad,
                          std::vector<unsigned char>& out) {
    if (s == Storage::kFloat) {
      const size_t at = out.size();
      out.resize(at + 12);
      std::memcpy(out.data() + at, r.data(), 12);
      return;
    }
    for (int k = 0; k < (pad ? 4 : 3); ++k) {
      const uint16_t q = static_cast<uint16_t>(k < 3 ? ToInt16(r[k]) : 0);
      out.push_back(q & 0xff);
      out.push_back(q >> 8);
    }
  }

  tinygltf::Model model_;
};

absl::Status CheckRig(const Mesh& base, const std::vector<RigShape>& shapes,
                      const GlbRigOptions& o) {
  if (base.num_vertices() == 0 || base.num_faces() == 0) {
    return absl::InvalidArgumentError(
        "a glTF rig needs a base with vertices and triangles");
  }
  if (!base.positions.allFinite()) {
    return absl::InvalidArgumentError("the base has a non-finite position");
  }
  if ((base.triangles.array() < 0).any() ||
      (base.triangles.array() >= base.num_vertices()).any()) {
    return absl::InvalidArgumentError(
        absl::StrCat("a triangle of the base indexes outside its ",
                     base.num_vertices(), " vertices"));
  }
  if (!(o.zero_below_mm >= 0) || !std::isfinite(o.zero_below_mm) ||
      !(o.zero_normal_below >= 0) || !std::isfinite(o.zero_normal_below)) {
    return absl::InvalidArgumentError(
        "zero_below_mm and zero_normal_below must be finite and >= 0");
  }
  std::set<std::string> names;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const RigShape& s = shapes[i];
    if (s.name.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("shape ", i, " has no name"));
    }
    if (!names.insert(s.name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat("shape name \"", s.name, "\" is repeated"));
    }
    if (s.positions.rows() != base.num_vertices()) {
      return absl::InvalidArgumentError(
          absl::StrCat("shape \"", s.name, "\" has ", s.positions.rows(),
                       " vertices, the base ", base.num_vertices()));
    }
    if (!s.positions.allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat("shape \"", s.name, "\" has a non-finite position"));
    }
  }
  const GlbWeightAnimation& a = o.animation;
  if (a.times.empty()) return absl::OkStatus();
  if (a.weights.size() != a.times.size() * shapes.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the animation has ", a.weights.size(), " weights; ",
                     a.times.size(), " frames x ", shapes.size(),
                     " targets need ", a.times.size() * shapes.size()));
  }
  for (size_t f = 0; f < a.times.size(); ++f) {
    if (!std::isfinite(a.times[f]) || a.times[f] < 0 ||
        (f > 0 && !(a.times[f] > a.times[f - 1]))) {
      return absl::InvalidArgumentError(absl::StrCat(
          "animation frame ", f, ": times must be finite, >= 0 and increase"));
    }
  }
  for (const float w : a.weights) {
    if (!std::isfinite(w)) {
      return absl::InvalidArgumentError(
          "the animation has a non-finite weight");
    }
  }
  return absl::OkStatus();
}

// The weight animation of node 0 (CheckRig checked it).
void AddWeightAnimation(const GlbWeightAnimation& a, GlbBuilder& b) {
  auto floats = [&b](const std::vector<float>& v, bool bounds) {
    std::vector<unsigned char> bytes(v.size() * 4);
    std::memcpy(bytes.data(), v.data(), bytes.size());
    tinygltf::Accessor acc;
    acc.bufferView = b.AddView(bytes, 0, 0);
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.type = TINYGLTF_TYPE_SCALAR;
    acc.count = v.size();
    if (bounds) {
      acc.minValues = {*std::min_element(v.begin(), v.end())};
      acc.maxValues = {*std::max_element(v.begin(), v.end())};
    }
    return b.AddAccessor(std::move(acc));
  };
  tinygltf::AnimationSampler sampler;
  sampler.input = floats(a.times, /*bounds=*/true);  // glTF requires bounds
  sampler.output = floats(a.weights, /*bounds=*/false);
  sampler.interpolation = "LINEAR";
  tinygltf::AnimationChannel channel;
  channel.sampler = 0;
  channel.target_node = 0;
  channel.target_path = "weights";
  tinygltf::Animation anim;
  anim.name = a.name;
  anim.samplers.push_back(std::move(sampler));
  anim.channels.push_back(std::move(channel));
  b.model().animations.push_back(std::move(anim));
}

// Rows shorter than `below` set to zero.
void ZeroShortRows(float below, Values& d) {
  for (int64_t i = 0; i < d.rows(); ++i) {
    if (d.row(i).norm() < below) d.row(i).setZero();
  }
}

tinygltf::Value StringList(const std::vector<std::string>& names) {
  tinygltf::Value::Array a;
  for (const std::string& n : names) a.emplace_back(n);
  return tinygltf::Value(std::move(a));
}

// The node's frame: metres, or with quantization [-1, 1] around the centre
// of the base's box, by its largest half-extent (or a larger delta's
// length, so that every delta fits).
struct Frame {
  Eigen::RowVector3d centre = Eigen::RowVector3d::Zero();  // mm
  double unit_mm = 1.0 / kMetresPerMm;                     // mm per frame unit

  Frame(const Mesh& base, const std::vector<RigShape>& shapes, bool quantize) {
    if (!quantize) return;
    const Eigen::RowVector3d lo =
        base.positions.colwise().minCoeff().cast<double>();
    const Eigen::RowVector3d hi =
        base.positions.colwise().maxCoeff().cast<double>();
    centre = (lo + hi) / 2;
    double extent = ((hi - lo) / 2).maxCoeff();
    for (const RigShape& s : shapes) {
      extent = std::max<double>(
          extent, (s.positions - base.positions).cwiseAbs().maxCoeff());
    }
    unit_mm = std::max(extent, 1e-6);
  }
  Values Of(const Positions& p) const {
    return ((p.cast<double>().rowwise() - centre) / unit_mm).cast<float>();
  }
};

int AddIndices(const Triangles& triangles, int64_t vertices, GlbBuilder& b) {
  const int bytes = vertices <= 65535 ? 2 : 4;
  std::vector<unsigned char> idx;
  idx.reserve(triangles.size() * bytes);
  for (int64_t i = 0; i < triangles.size(); ++i) {
    const uint32_t v = static_cast<uint32_t>(triangles.data()[i]);
    for (int k = 0; k < bytes; ++k) idx.push_back((v >> (8 * k)) & 0xff);
  }
  tinygltf::Accessor a;
  a.bufferView = b.AddView(idx, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, 0);
  a.componentType = bytes == 2 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                               : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  a.type = TINYGLTF_TYPE_SCALAR;
  a.count = static_cast<size_t>(triangles.size());
  return b.AddAccessor(std::move(a));
}

// One morph target per shape on `prim`, its name in `names`: deltas and
// normals computed on the base's vertices, written per split vertex.
void AddTargets(const Mesh& base, const Positions& base_normals,
                const std::vector<RigShape>& shapes, const Frame& frame,
                const UvSplit& split, const GlbRigOptions& o, GlbBuilder& b,
                tinygltf::Primitive& prim, std::vector<std::string>& names) {
  const Storage storage = o.quantize ? Storage::kInt16 : Storage::kFloat;
  const Values base_frame = frame.Of(base.positions);
  for (const RigShape& s : shapes) {
    names.push_back(s.name);
    Values d = split.Gather<Values>(frame.Of(s.positions) - base_frame);
    ZeroShortRows(static_cast<float>(o.zero_below_mm / frame.unit_mm), d);
    std::map<std::string, int> target;
    target["POSITION"] =
        b.AddVec3(d, storage, o.sparse && !o.meshopt, /*bounds=*/true);
    if (o.normals) {
      Values dn = split.Gather<Values>(
          VertexNormals(Mesh{s.positions, base.triangles}) - base_normals);
      ZeroShortRows(o.zero_normal_below, dn);
      // A normal delta component can reach 2 (a flipped normal inside the
      // mouth); int16 holds [-1, 1], so such a target keeps float normals.
      const Storage ns =
          dn.cwiseAbs().maxCoeff() <= 1.0f ? storage : Storage::kFloat;
      target["NORMAL"] =
          b.AddVec3(dn, ns, o.sparse && !o.meshopt, /*bounds=*/false);
    }
    prim.targets.push_back(std::move(target));
  }
}

// The vertices written: the base's, or split at the seams of
// `corner_uvs`.
absl::StatusOr<UvSplit> WrittenVertices(const Mesh& base,
                                        const CornerUvs& corner_uvs) {
  if (corner_uvs.rows() > 0) {
    return SplitAtUvSeams(base.triangles, base.num_vertices(), corner_uvs);
  }
  UvSplit split;
  split.source.resize(static_cast<size_t>(base.num_vertices()));
  for (size_t i = 0; i < split.source.size(); ++i) {
    split.source[i] = static_cast<int32_t>(i);
  }
  split.triangles = base.triangles;
  return split;
}

}  // namespace

absl::StatusOr<std::string> EncodeRigGlb(const Mesh& base,
                                         const std::vector<RigShape>& shapes,
                                         const GlbRigOptions& options) {
  if (absl::Status s = CheckRig(base, shapes, options); !s.ok()) return s;
  ASSIGN_OR_RETURN(const UvSplit split,
                   WrittenVertices(base, options.corner_uvs));
  const Storage storage = options.quantize ? Storage::kInt16 : Storage::kFloat;
  const Frame frame(base, shapes, options.quantize);
  GlbBuilder b;
  tinygltf::Model& m = b.model();
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] =
      b.AddVec3(split.Gather<Values>(frame.Of(base.positions)), storage,
                /*sparse=*/false, /*bounds=*/true);
  Positions base_normals;
  if (options.normals) {
    base_normals = VertexNormals(base);
    prim.attributes["NORMAL"] =
        b.AddVec3(split.Gather<Values>(base_normals), storage,
                  /*sparse=*/false, /*bounds=*/false);
  }
  if (split.uvs.rows() > 0) {
    prim.attributes["TEXCOORD_0"] = b.AddTexcoords(split.uvs);
  }
  prim.indices =
      AddIndices(split.triangles, static_cast<int64_t>(split.source.size()), b);
  tinygltf::Mesh mesh;
  mesh.name = options.mesh_name;
  std::vector<std::string> names;
  AddTargets(base, base_normals, shapes, frame, split, options, b, prim, names);
  mesh.weights.assign(shapes.size(), 0.0);
  mesh.primitives.push_back(std::move(prim));
  tinygltf::Value::Object extras;
  extras["targetNames"] = StringList(names);
  if (!options.omitted_names.empty()) {
    extras["omittedTargetNames"] = StringList(options.omitted_names);
  }
  mesh.extras = tinygltf::Value(std::move(extras));
  m.meshes.push_back(std::move(mesh));

  tinygltf::Node node;
  node.mesh = 0;
  node.name = options.mesh_name;
  if (options.quantize) {
    const double s = frame.unit_mm * kMetresPerMm;
    node.scale = {s, s, s};
    for (int k = 0; k < 3; ++k) {
      node.translation.push_back(frame.centre[k] * kMetresPerMm);
    }
    m.extensionsUsed.push_back(kQuantization);
    m.extensionsRequired.push_back(kQuantization);
  }
  m.nodes.push_back(std::move(node));
  if (!options.animation.times.empty()) {
    AddWeightAnimation(options.animation, b);
  }
  tinygltf::Scene scene;
  scene.nodes = {0};
  m.scenes.push_back(std::move(scene));
  m.defaultScene = 0;

  tinygltf::TinyGLTF writer;
  std::ostringstream out;
  if (!writer.WriteGltfSceneToStream(&m, out, /*prettyPrint=*/false,
                                     /*writeBinary=*/true)) {
    return absl::InternalError("tinygltf could not write the .glb");
  }
  if (!options.meshopt) return out.str();
  return CompressGlbWithMeshopt(out.str());
}

}  // namespace facetune
