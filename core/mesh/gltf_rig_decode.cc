// DecodeRigGlb (gltf_rig.h): a .glb rig back to millimetres.
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#include <tiny_gltf.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/gltf_meshopt.h"
#include "core/mesh/gltf_rig.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

constexpr double kMmPerMetre = 1e3;

absl::Status Bad(const std::string& what) {
  return absl::InvalidArgumentError(
      absl::StrCat("not a facetune glTF rig: ", what));
}

size_t ComponentBytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

// One component as a double, normalized as glTF defines it.
double Component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const double v = static_cast<int8_t>(*p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? *p / 255.0 : *p;
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

// `count` elements of `comps` components from a buffer view, checked
// against the buffer's size.
absl::StatusOr<std::vector<double>> ReadElements(const tinygltf::Model& m,
                                                 int view_index, size_t offset,
                                                 size_t count, int comps,
                                                 int type, bool normalized) {
  if (view_index < 0 || view_index >= static_cast<int>(m.bufferViews.size())) {
    return Bad(absl::StrCat("buffer view ", view_index, " does not exist"));
  }
  const tinygltf::BufferView& view = m.bufferViews[view_index];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(m.buffers.size())) {
    return Bad("a buffer view names no buffer");
  }
  const std::vector<unsigned char>& data = m.buffers[view.buffer].data;
  const size_t size = ComponentBytes(type);
  if (size == 0) return Bad(absl::StrCat("component type ", type));
  const size_t element = size * comps;
  const size_t stride = view.byteStride != 0 ? view.byteStride : element;
  const size_t start = view.byteOffset + offset;
  if (count > 0 &&
      (stride < element || view.byteOffset + view.byteLength > data.size() ||
       offset + (count - 1) * stride + element > view.byteLength)) {
    return Bad(absl::StrCat("buffer view ", view_index, " (", view.byteLength,
                            " bytes) is too short for ", count, " elements of ",
                            element, " bytes every ", stride, " from byte ",
                            offset));
  }
  std::vector<double> out(count * comps);
  for (size_t i = 0; i < count; ++i) {
    for (int k = 0; k < comps; ++k) {
      out[i * comps + k] = Component(
          data.data() + start + i * stride + k * size, type, normalized);
    }
  }
  return out;
}

// A dense VEC2 accessor of `count` texture coordinates as [count, 2], v
// flipped back to OBJ's convention.
absl::StatusOr<Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor>>
ReadTexcoords(const tinygltf::Model& m, int index, size_t count) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) {
    return Bad("TEXCOORD_0 names no accessor");
  }
  const tinygltf::Accessor& a = m.accessors[index];
  if (a.type != TINYGLTF_TYPE_VEC2 || a.count != count || a.sparse.isSparse) {
    return Bad("TEXCOORD_0 is not a dense VEC2 per vertex");
  }
  ASSIGN_OR_RETURN(const std::vector<double> uv,
                   ReadElements(m, a.bufferView, a.byteOffset, count, 2,
                                a.componentType, a.normalized));
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> out(
      static_cast<int64_t>(count), 2);
  for (size_t i = 0; i < count; ++i) {
    out(static_cast<int64_t>(i), 0) = static_cast<float>(uv[2 * i]);
    out(static_cast<int64_t>(i), 1) = static_cast<float>(1.0 - uv[2 * i + 1]);
  }
  return out;
}

// A VEC3 accessor as [count, 3], sparse values applied.
absl::StatusOr<Eigen::MatrixX3d> ReadVec3(const tinygltf::Model& m, int index,
                                          int64_t expected_count) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) {
    return Bad(absl::StrCat("accessor ", index, " does not exist"));
  }
  const tinygltf::Accessor& a = m.accessors[index];
  if (a.type != TINYGLTF_TYPE_VEC3 ||
      static_cast<int64_t>(a.count) != expected_count) {
    return Bad(absl::StrCat("accessor ", index, " is not ", expected_count,
                            " VEC3 elements"));
  }
  Eigen::MatrixX3d out = Eigen::MatrixX3d::Zero(expected_count, 3);
  if (a.bufferView >= 0) {
    ASSIGN_OR_RETURN(const std::vector<double> v,
                     ReadElements(m, a.bufferView, a.byteOffset, a.count, 3,
                                  a.componentType, a.normalized));
    for (int64_t i = 0; i < expected_count; ++i) {
      for (int k = 0; k < 3; ++k) out(i, k) = v[i * 3 + k];
    }
  }
  if (a.sparse.isSparse) {
    const size_t n = static_cast<size_t>(a.sparse.count);
    ASSIGN_OR_RETURN(const std::vector<double> idx,
                     ReadElements(m, a.sparse.indices.bufferView,
                                  a.sparse.indices.byteOffset, n, 1,
                                  a.sparse.indices.componentType, false));
    ASSIGN_OR_RETURN(
        const std::vector<double> val,
        ReadElements(m, a.sparse.values.bufferView, a.sparse.values.byteOffset,
                     n, 3, a.componentType, a.normalized));
    for (size_t j = 0; j < n; ++j) {
      const double i = idx[j];
      if (i < 0 || i >= expected_count) {
        return Bad(absl::StrCat("accessor ", index, " has a sparse index ", i,
                                " out of range"));
      }
      for (int k = 0; k < 3; ++k)
        out(static_cast<int64_t>(i), k) = val[j * 3 + k];
    }
  }
  return out;
}

absl::StatusOr<std::vector<std::string>> Names(const tinygltf::Value& extras,
                                               const char* key) {
  std::vector<std::string> names;
  if (!extras.IsObject() || !extras.Has(key)) return names;
  const tinygltf::Value& list = extras.Get(key);
  if (!list.IsArray())
    return Bad(absl::StrCat("extras.", key, " is not a list"));
  for (size_t i = 0; i < list.ArrayLen(); ++i) {
    if (!list.Get(static_cast<int>(i)).IsString()) {
      return Bad(absl::StrCat("extras.", key, " holds a non-string"));
    }
    names.push_back(list.Get(static_cast<int>(i)).Get<std::string>());
  }
  return names;
}

// The model of a .glb of one mesh with one primitive on one node placed by
// translation and scale.
absl::StatusOr<tinygltf::Model> LoadRigModel(const std::string& glb) {
  tinygltf::TinyGLTF loader;
  tinygltf::Model m;
  std::string err, warn;
  if (!loader.LoadBinaryFromMemory(
          &m, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
          static_cast<unsigned int>(glb.size()))) {
    return Bad(err.empty() ? "tinygltf could not parse it" : err);
  }
  if (m.meshes.size() != 1 || m.meshes[0].primitives.size() != 1) {
    return Bad("it must hold one mesh with one primitive");
  }
  if (m.nodes.size() != 1 || !m.nodes[0].matrix.empty() ||
      !m.nodes[0].rotation.empty()) {
    return Bad("it must hold one node placed by translation and scale");
  }
  return m;
}

// A .glb without EXT_meshopt_compression.
absl::StatusOr<DecodedRig> DecodePlainGlb(const std::string& glb) {
  ASSIGN_OR_RETURN(const tinygltf::Model m, LoadRigModel(glb));
  const tinygltf::Node& node = m.nodes[0];
  Eigen::RowVector3d scale = Eigen::RowVector3d::Ones();
  Eigen::RowVector3d translation = Eigen::RowVector3d::Zero();
  for (int k = 0; k < 3 && node.scale.size() == 3; ++k)
    scale[k] = node.scale[k];
  for (int k = 0; k < 3 && node.translation.size() == 3; ++k) {
    translation[k] = node.translation[k];
  }
  const tinygltf::Mesh& mesh = m.meshes[0];
  const tinygltf::Primitive& prim = mesh.primitives[0];
  if (prim.mode != TINYGLTF_MODE_TRIANGLES || prim.indices < 0 ||
      !prim.attributes.count("POSITION")) {
    return Bad("its primitive must be indexed triangles with POSITION");
  }
  const int pos = prim.attributes.at("POSITION");
  if (pos < 0 || pos >= static_cast<int>(m.accessors.size())) {
    return Bad("POSITION names no accessor");
  }
  const int64_t v = static_cast<int64_t>(m.accessors[pos].count);
  DecodedRig rig;
  rig.extensions_required = m.extensionsRequired;
  ASSIGN_OR_RETURN(const Eigen::MatrixX3d p, ReadVec3(m, pos, v));
  const auto to_mm = [&](const Eigen::MatrixX3d& x, bool place) -> Positions {
    Eigen::MatrixX3d y = x.array().rowwise() * scale.array();
    if (place) y.rowwise() += translation;
    return (y * kMmPerMetre).cast<float>();
  };
  rig.base.positions = to_mm(p, true);
  if (prim.attributes.count("NORMAL")) {
    ASSIGN_OR_RETURN(const Eigen::MatrixX3d n,
                     ReadVec3(m, prim.attributes.at("NORMAL"), v));
    rig.base_normals = n.cast<float>();
  }
  if (prim.attributes.count("TEXCOORD_0")) {
    ASSIGN_OR_RETURN(rig.uvs, ReadTexcoords(m, prim.attributes.at("TEXCOORD_0"),
                                            static_cast<size_t>(v)));
  }
  const tinygltf::Accessor& ia = m.accessors[prim.indices];
  if (ia.type != TINYGLTF_TYPE_SCALAR || ia.count % 3 != 0) {
    return Bad("the indices are not a list of triangles");
  }
  ASSIGN_OR_RETURN(const std::vector<double> idx,
                   ReadElements(m, ia.bufferView, ia.byteOffset, ia.count, 1,
                                ia.componentType, false));
  rig.base.triangles.resize(static_cast<int64_t>(ia.count / 3), 3);
  for (size_t i = 0; i < idx.size(); ++i) {
    if (idx[i] >= v)
      return Bad(absl::StrCat("index ", idx[i], " out of range"));
    rig.base.triangles.data()[i] = static_cast<int32_t>(idx[i]);
  }
  ASSIGN_OR_RETURN(const std::vector<std::string> names,
                   Names(mesh.extras, "targetNames"));
  if (names.size() != prim.targets.size()) {
    return Bad(absl::StrCat(prim.targets.size(), " morph targets and ",
                            names.size(), " extras.targetNames"));
  }
  ASSIGN_OR_RETURN(rig.omitted_names, Names(mesh.extras, "omittedTargetNames"));
  for (size_t t = 0; t < prim.targets.size(); ++t) {
    const auto it = prim.targets[t].find("POSITION");
    if (it == prim.targets[t].end()) {
      return Bad(absl::StrCat("morph target ", t, " has no POSITION"));
    }
    ASSIGN_OR_RETURN(const Eigen::MatrixX3d d, ReadVec3(m, it->second, v));
    rig.shapes.push_back({names[t], rig.base.positions + to_mm(d, false)});
  }
  return rig;
}

}  // namespace

absl::StatusOr<DecodedRig> DecodeRigGlb(std::string_view glb) {
  // tinygltf does not read EXT_meshopt_compression: decoded first.
  absl::StatusOr<std::string> plain = DecompressGlbMeshopt(glb);
  if (!plain.ok()) return Bad(std::string(plain.status().message()));
  return DecodePlainGlb(*plain);
}

}  // namespace facetune
