#include "core/mesh/obj_reader.h"

#include <charconv>
#include <cstdint>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r'; }

absl::string_view Token(const char** p, const char* end) {
  return ObjToken(p, end);
}

bool ParseFloat(absl::string_view t, float* out) {
  if (t.empty()) return false;
  const char* first = t.data();
  if (*first == '+') ++first;  // from_chars rejects a leading '+'
  const auto r = std::from_chars(first, t.data() + t.size(), *out);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

// `n` (<= 3) floats from the rest of the line appended to `out`; false
// when one does not parse.
bool ParseFloats(const char** q, const char* eol, int n,
                 std::vector<float>* out) {
  float c[3];
  for (int k = 0; k < n; ++k) {
    if (!ParseFloat(Token(q, eol), &c[k])) return false;
  }
  out->insert(out->end(), c, c + n);
  return true;
}

// The vt index of face token `t` ("i/t", "i/t/n"; negative counts back from
// the last of `count` vt records), -1 for a token without one.
absl::StatusOr<int64_t> UvIndex(absl::string_view t, size_t count) {
  const size_t slash = t.find('/');
  if (slash == absl::string_view::npos) return -1;
  absl::string_view idx = t.substr(slash + 1);
  idx = idx.substr(0, idx.find('/'));
  if (idx.empty()) return -1;
  int64_t i = 0;
  const auto r = std::from_chars(idx.data(), idx.data() + idx.size(), i);
  const int64_t n = static_cast<int64_t>(count);
  const int64_t at = i > 0 ? i - 1 : n + i;
  if (r.ec != std::errc() || r.ptr != idx.data() + idx.size() || i == 0 ||
      at < 0 || at >= n) {
    return absl::InvalidArgumentError(absl::StrCat(
        "texture index \"", idx, "\" not among the ", n, " vt records"));
  }
  return at;
}

// Every corner's UV, or none when no corner names one; InvalidArgument when
// only some do.
absl::StatusOr<CornerUvs> GatherCornerUvs(const std::vector<float>& vt,
                                          const std::vector<int64_t>& corner,
                                          const std::string& name) {
  int64_t with = 0;
  for (const int64_t c : corner) with += c >= 0;
  if (with == 0) return CornerUvs();
  if (with < static_cast<int64_t>(corner.size())) {
    return absl::InvalidArgumentError(absl::StrCat(
        name, ": ", static_cast<int64_t>(corner.size()) - with, " of ",
        corner.size(), " face corners have no texture index"));
  }
  CornerUvs out(static_cast<int64_t>(corner.size()), 2);
  for (size_t k = 0; k < corner.size(); ++k) {
    const size_t at = static_cast<size_t>(corner[k]) * 2;
    out(static_cast<int64_t>(k), 0) = vt[at];
    out(static_cast<int64_t>(k), 1) = vt[at + 1];
  }
  return out;
}

}  // namespace

absl::StatusOr<Mesh> ParseObj(absl::string_view text, const std::string& name,
                              CornerUvs* corner_uvs) {
  std::vector<float> xyz;
  std::vector<int32_t> tri;
  std::vector<int64_t> poly;
  // With corner_uvs: the vt records, each corner's UV index (-1: none).
  std::vector<float> vt;
  std::vector<int64_t> poly_uv, corner_uv;
  const char* p = text.data();
  const char* const end = text.data() + text.size();
  int64_t line = 0;
  const auto bad = [&](absl::string_view what) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot parse ", name, ":", line, ": ", what));
  };
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(
        std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (eol == nullptr) eol = end;
    const char* q = p;
    const absl::string_view kind = Token(&q, eol);
    if (kind == "v" || (kind == "vt" && corner_uvs != nullptr)) {
      const bool position = kind == "v";
      if (!ParseFloats(&q, eol, position ? 3 : 2, position ? &xyz : &vt)) {
        return bad(absl::StrCat(
            position ? "bad vertex \"" : "bad texture vertex \"",
            absl::string_view(p, static_cast<size_t>(eol - p)), "\""));
      }
    } else if (kind == "f") {
      poly.clear();
      poly_uv.clear();
      for (absl::string_view t = Token(&q, eol); !t.empty();
           t = Token(&q, eol)) {
        const size_t slash = t.find('/');
        const absl::string_view idx = t.substr(0, slash);
        int64_t i = 0;
        const auto r = std::from_chars(idx.data(), idx.data() + idx.size(), i);
        if (r.ec != std::errc() || r.ptr != idx.data() + idx.size() || i == 0) {
          return bad(absl::StrCat("bad face index \"", t, "\""));
        }
        const int64_t nv = static_cast<int64_t>(xyz.size() / 3);
        poly.push_back(i > 0 ? i - 1 : nv + i);
        if (corner_uvs != nullptr) {
          absl::StatusOr<int64_t> uv = UvIndex(t, vt.size() / 2);
          if (!uv.ok()) return bad(uv.status().message());
          poly_uv.push_back(*uv);
        }
      }
      if (poly.size() < 3) return bad("a face needs 3 or more vertices");
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        for (int64_t v : {poly[0], poly[k], poly[k + 1]}) {
          if (v < 0 || v > INT32_MAX) return bad("face index out of range");
          tri.push_back(static_cast<int32_t>(v));
        }
        if (corner_uvs != nullptr) {
          corner_uv.insert(corner_uv.end(),
                           {poly_uv[0], poly_uv[k], poly_uv[k + 1]});
        }
      }
    }
    p = eol + 1;
  }
  Mesh m;
  m.positions = Eigen::Map<const Positions>(
      xyz.data(), static_cast<int64_t>(xyz.size() / 3), 3);
  m.triangles = Eigen::Map<const Triangles>(
      tri.data(), static_cast<int64_t>(tri.size() / 3), 3);
  if (corner_uvs != nullptr) {
    ASSIGN_OR_RETURN(*corner_uvs, GatherCornerUvs(vt, corner_uv, name));
  }
  return m;
}

absl::string_view ObjToken(const char** p, const char* end) {
  while (*p < end && IsSpace(**p)) ++*p;
  const char* start = *p;
  while (*p < end && !IsSpace(**p)) ++*p;
  return absl::string_view(start, static_cast<size_t>(*p - start));
}

}  // namespace facetune
