#include "core/mesh/uv_seams.h"

#include <cstring>
#include <map>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

// A UV's bits, so that equal UVs compare equal and order is total.
std::pair<uint32_t, uint32_t> Bits(float u, float v) {
  uint32_t a, b;
  std::memcpy(&a, &u, 4);
  std::memcpy(&b, &v, 4);
  return {a, b};
}

}  // namespace

absl::Status CheckCornerUvs(int64_t faces, const CornerUvs& uvs) {
  if (uvs.rows() == 0) return absl::OkStatus();
  if (uvs.rows() != 3 * faces) {
    return absl::InvalidArgumentError(
        absl::StrCat("corner UVs: ", uvs.rows(), " UVs for ", faces,
                     " triangles; one per corner needs ", 3 * faces));
  }
  if (!uvs.allFinite()) {
    return absl::InvalidArgumentError("corner UVs: a UV is not finite");
  }
  return absl::OkStatus();
}

absl::StatusOr<UvSplit> SplitAtUvSeams(const Triangles& triangles,
                                       int64_t vertices, const CornerUvs& uvs) {
  const int64_t f = triangles.rows();
  if (uvs.rows() == 0 && f > 0) {
    return absl::InvalidArgumentError("corner UVs: none given");
  }
  RETURN_IF_ERROR(CheckCornerUvs(f, uvs));
  UvSplit out;
  out.source.resize(static_cast<size_t>(vertices));
  for (int64_t i = 0; i < vertices; ++i) {
    out.source[static_cast<size_t>(i)] = static_cast<int32_t>(i);
  }
  std::vector<std::pair<float, float>> uv(static_cast<size_t>(vertices),
                                          {0.0f, 0.0f});
  std::vector<bool> used(static_cast<size_t>(vertices), false);
  // (vertex, UV bits) -> split vertex, for the copies.
  std::map<std::pair<int32_t, std::pair<uint32_t, uint32_t>>, int32_t> copies;
  out.triangles.resize(f, 3);
  for (int64_t t = 0; t < f; ++t) {
    for (int c = 0; c < 3; ++c) {
      const int32_t v = triangles(t, c);
      if (v < 0 || v >= vertices) {
        return absl::InvalidArgumentError(absl::StrCat(
            "triangle ", t, " indexes vertex ", v, " of ", vertices));
      }
      const float u = uvs(3 * t + c, 0), w = uvs(3 * t + c, 1);
      const size_t vi = static_cast<size_t>(v);
      if (!used[vi]) {
        used[vi] = true;
        uv[vi] = {u, w};
        out.triangles(t, c) = v;
        continue;
      }
      if (Bits(uv[vi].first, uv[vi].second) == Bits(u, w)) {
        out.triangles(t, c) = v;
        continue;
      }
      const auto key = std::make_pair(v, Bits(u, w));
      auto it = copies.find(key);
      if (it == copies.end()) {
        it = copies.emplace(key, static_cast<int32_t>(out.source.size())).first;
        out.source.push_back(v);
        uv.emplace_back(u, w);
      }
      out.triangles(t, c) = it->second;
    }
  }
  out.uvs.resize(static_cast<int64_t>(uv.size()), 2);
  for (size_t i = 0; i < uv.size(); ++i) {
    out.uvs(static_cast<int64_t>(i), 0) = uv[i].first;
    out.uvs(static_cast<int64_t>(i), 1) = uv[i].second;
  }
  return out;
}

}  // namespace facetune
