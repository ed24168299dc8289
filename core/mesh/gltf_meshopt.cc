#include "core/mesh/gltf_meshopt.h"

#include <meshoptimizer.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"
#include "nlohmann/json.hpp"

namespace facetune {
namespace {

using json = nlohmann::json;

constexpr char kExtension[] = "EXT_meshopt_compression";
constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kJsonChunk = 0x4E4F534A;
constexpr uint32_t kBinChunk = 0x004E4942;
constexpr int kElementArrayBuffer = 34963;

uint32_t Le32(const char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
void PutLe32(uint32_t v, std::string* out) {
  out->append(reinterpret_cast<const char*>(&v), 4);
}
// [offset, offset + length) lies in a buffer of `size` bytes (no overflow).
bool InRange(size_t offset, size_t length, size_t size) {
  return offset <= size && length <= size - offset;
}

// Decoded views are at most this large (a rig's are a few MB).
constexpr size_t kMaxDecodedView = size_t{1} << 30;

void Align4(std::string* s, char pad) {
  s->resize((s->size() + 3) / 4 * 4, pad);
}

struct Glb {
  json gltf;
  std::string bin;
};

absl::StatusOr<Glb> ParseGlb(std::string_view b) {
  if (b.size() < 20 || Le32(b.data()) != kGlbMagic || Le32(b.data() + 4) != 2 ||
      Le32(b.data() + 8) != b.size()) {
    return absl::InvalidArgumentError("not a glTF 2.0 binary (.glb) file");
  }
  const uint32_t json_len = Le32(b.data() + 12);
  if (Le32(b.data() + 16) != kJsonChunk || json_len > b.size() - 20) {
    return absl::InvalidArgumentError(".glb: no JSON chunk first");
  }
  Glb g;
  g.gltf =
      json::parse(b.substr(20, json_len), nullptr, /*allow_exceptions=*/false);
  if (g.gltf.is_discarded() || !g.gltf.is_object()) {
    return absl::InvalidArgumentError(".glb: the JSON chunk does not parse");
  }
  const size_t at = 20 + json_len;
  if (at + 8 <= b.size()) {
    const uint32_t bin_len = Le32(b.data() + at);
    if (Le32(b.data() + at + 4) != kBinChunk || bin_len > b.size() - at - 8) {
      return absl::InvalidArgumentError(".glb: a broken BIN chunk");
    }
    g.bin.assign(b.substr(at + 8, bin_len));
  }
  return g;
}

std::string WriteGlb(const json& gltf, std::string bin) {
  std::string text = gltf.dump();
  Align4(&text, ' ');
  Align4(&bin, '\0');
  std::string out;
  PutLe32(kGlbMagic, &out);
  PutLe32(2, &out);
  PutLe32(static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()), &out);
  PutLe32(static_cast<uint32_t>(text.size()), &out);
  PutLe32(kJsonChunk, &out);
  out += text;
  PutLe32(static_cast<uint32_t>(bin.size()), &out);
  PutLe32(kBinChunk, &out);
  out += bin;
  return out;
}

size_t ElementBytes(const json& accessor) {
  const int c = accessor.value("componentType", 0);
  const size_t component = c == 5126 || c == 5125   ? 4
                           : c == 5122 || c == 5123 ? 2
                                                    : 1;
  const std::string type = accessor.value("type", "");
  const size_t n = type == "SCALAR" ? 1
                   : type == "VEC2" ? 2
                   : type == "VEC3" ? 3
                   : type == "VEC4" ? 4
                                    : 0;
  return component * n;
}

// What the accessors say of each view: its element size and count (0 when
// no single dense accessor reads it, e.g. a sparse accessor's views).
struct ViewUse {
  size_t element = 0, count = 0;
  bool shared = false;
};
std::vector<ViewUse> Uses(const json& gltf) {
  std::vector<ViewUse> uses(gltf.value("bufferViews", json::array()).size());
  for (const json& a : gltf.value("accessors", json::array())) {
    if (a.contains("sparse")) {
      for (const char* part : {"indices", "values"}) {
        const size_t v = a["sparse"][part].value("bufferView", size_t{0});
        if (v < uses.size()) uses[v].shared = true;
      }
    }
    if (!a.contains("bufferView")) continue;
    const size_t v = a["bufferView"].get<size_t>();
    if (v >= uses.size()) continue;
    if (uses[v].element != 0) uses[v].shared = true;
    uses[v].element = ElementBytes(a);
    uses[v].count = a.value("count", size_t{0});
  }
  return uses;
}

// One view compressed into `out` (its extension object set), or copied.
void CompressView(json& view, const ViewUse& use, const std::string& bin,
                  std::string* out) {
  const size_t offset = view.value("byteOffset", size_t{0});
  const size_t length = view.value("byteLength", size_t{0});
  const size_t stride = view.value("byteStride", use.element);
  const auto* data =
      reinterpret_cast<const unsigned char*>(bin.data() + offset);
  const bool index = view.value("target", 0) == kElementArrayBuffer;
  std::vector<unsigned char> encoded;
  std::string mode;
  if (!use.shared && index && (use.element == 2 || use.element == 4) &&
      use.count % 3 == 0 && use.count * use.element == length) {
    std::vector<unsigned int> indices(use.count);
    for (size_t i = 0; i < use.count; ++i) {
      indices[i] =
          use.element == 2
              ? static_cast<unsigned int>(data[2 * i] | data[2 * i + 1] << 8)
              : Le32(reinterpret_cast<const char*>(data) + 4 * i);
    }
    encoded.resize(meshopt_encodeIndexBufferBound(use.count, use.count));
    encoded.resize(meshopt_encodeIndexBuffer(encoded.data(), encoded.size(),
                                             indices.data(), use.count));
    mode = "TRIANGLES";
  } else if (!use.shared && !index && use.element > 0 && stride % 4 == 0 &&
             stride <= 256 && use.count * stride == length) {
    encoded.resize(meshopt_encodeVertexBufferBound(use.count, stride));
    encoded.resize(meshopt_encodeVertexBuffer(encoded.data(), encoded.size(),
                                              data, use.count, stride));
    mode = "ATTRIBUTES";
  }
  Align4(out, '\0');
  if (mode.empty() || encoded.empty()) {  // copied as it is
    view["buffer"] = 0;
    view["byteOffset"] = out->size();
    out->append(bin, offset, length);
    return;
  }
  view["buffer"] = 1;  // the fallback's layout: the views' own offsets
  view["extensions"][kExtension] = {
      {"buffer", 0},
      {"byteOffset", out->size()},
      {"byteLength", encoded.size()},
      {"byteStride", index ? use.element : stride},
      {"count", use.count},
      {"mode", mode}};
  out->append(encoded.begin(), encoded.end());
}

void AddExtension(json& gltf, const char* name) {
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    json& l = gltf[list];
    if (std::find(l.begin(), l.end(), name) == l.end()) l.push_back(name);
  }
}

void RemoveExtension(json& gltf, const char* name) {
  for (const char* list : {"extensionsUsed", "extensionsRequired"}) {
    if (!gltf.contains(list)) continue;
    json kept = json::array();
    for (const json& e : gltf[list]) {
      if (e != name) kept.push_back(e);
    }
    if (kept.empty()) {
      gltf.erase(list);
    } else {
      gltf[list] = kept;
    }
  }
}

}  // namespace

absl::StatusOr<std::string> CompressGlbWithMeshopt(std::string_view glb) {
  try {
    auto g = ParseGlb(glb);
    if (!g.ok()) return g.status();
    json& gltf = g->gltf;
    if (gltf.value("buffers", json::array()).size() != 1) {
      return absl::InvalidArgumentError(".glb: not one buffer");
    }
    const std::vector<ViewUse> uses = Uses(gltf);
    std::string out;
    for (size_t v = 0; v < uses.size(); ++v) {
      json& view = gltf["bufferViews"][v];
      if (view.value("buffer", 0) != 0 ||
          !InRange(view.value("byteOffset", size_t{0}),
                   view.value("byteLength", size_t{0}), g->bin.size())) {
        return absl::InvalidArgumentError(
            absl::StrCat(".glb: bufferView ", v, " outside the BIN chunk"));
      }
      CompressView(view, uses[v], g->bin, &out);
    }
    gltf["buffers"] =
        json::array({{{"byteLength", out.size()}},
                     {{"byteLength", g->bin.size()},
                      {"extensions", {{kExtension, {{"fallback", true}}}}}}});
    AddExtension(gltf, kExtension);
    return WriteGlb(gltf, std::move(out));
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(".glb JSON: ", e.what()));
  }
}

absl::StatusOr<std::string> DecompressGlbMeshopt(std::string_view glb) {
  try {
    auto g = ParseGlb(glb);
    if (!g.ok()) return g.status();
    json& gltf = g->gltf;
    const json used = gltf.value("extensionsUsed", json::array());
    if (std::find(used.begin(), used.end(), kExtension) == used.end()) {
      return std::string(glb);
    }
    std::string out;
    json& views = gltf["bufferViews"];
    for (size_t v = 0; v < views.size(); ++v) {
      json& view = views[v];
      Align4(&out, '\0');
      const size_t length = view.value("byteLength", size_t{0});
      if (!view.contains("extensions") ||
          !view["extensions"].contains(kExtension)) {
        const size_t offset = view.value("byteOffset", size_t{0});
        if (view.value("buffer", 0) != 0 ||
            !InRange(offset, length, g->bin.size())) {
          return absl::InvalidArgumentError(
              absl::StrCat(".glb: bufferView ", v, " outside the BIN chunk"));
        }
        view["byteOffset"] = out.size();
        out.append(g->bin, offset, length);
        continue;
      }
      const json e = view["extensions"][kExtension];
      const size_t offset = e.value("byteOffset", size_t{0});
      const size_t bytes = e.at("byteLength").get<size_t>();
      const size_t stride = e.at("byteStride").get<size_t>();
      const size_t count = e.at("count").get<size_t>();
      const std::string mode = e.value("mode", "");
      // meshoptimizer's decoders assume these (they assert, or read out of
      // bounds, otherwise).
      const bool shape_ok = mode == "ATTRIBUTES"
                                ? stride > 0 && stride <= 256 && stride % 4 == 0
                                : mode == "TRIANGLES" &&
                                      (stride == 2 || stride == 4) &&
                                      count % 3 == 0;
      if (e.value("buffer", 0) != 0 || !InRange(offset, bytes, g->bin.size()) ||
          !shape_ok || count > kMaxDecodedView / stride ||
          count * stride < length) {
        return absl::InvalidArgumentError(absl::StrCat(
            ".glb: bufferView ", v, "'s compressed data is out of range"));
      }
      std::string decoded(count * stride, '\0');
      const auto* src =
          reinterpret_cast<const unsigned char*>(g->bin.data() + offset);
      const int rc =
          mode == "ATTRIBUTES" ? meshopt_decodeVertexBuffer(
                                     decoded.data(), count, stride, src, bytes)
          : mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(
                                      decoded.data(), count, stride, src, bytes)
                                : -100;
      if (rc != 0) {
        return absl::InvalidArgumentError(absl::StrCat(
            ".glb: bufferView ", v, "'s ", mode.empty() ? "unknown" : mode,
            " data does not decode (meshoptimizer ", rc, ")"));
      }
      view.erase("extensions");
      view["buffer"] = 0;
      view["byteOffset"] = out.size();
      out.append(decoded, 0, length);
    }
    gltf["buffers"] = json::array({{{"byteLength", out.size()}}});
    RemoveExtension(gltf, kExtension);
    return WriteGlb(gltf, std::move(out));
  } catch (const json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(".glb JSON: ", e.what()));
  }
}

}  // namespace facetune
