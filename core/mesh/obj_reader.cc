#include "core/mesh/obj_reader.h"

#include <charconv>
#include <cstdint>
#include <cstring>
#include <vector>

#include "absl/strings/str_cat.h"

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

}  // namespace

absl::StatusOr<Mesh> ParseObj(absl::string_view text, const std::string& name) {
  std::vector<float> xyz;
  std::vector<int32_t> tri;
  std::vector<int64_t> poly;
  const char* p = text.data();
  const char* const end = text.data() + text.size();
  int64_t line = 0;
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(
        std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (eol == nullptr) eol = end;
    const char* q = p;
    const absl::string_view kind = Token(&q, eol);
    if (kind == "v") {
      float v[3];
      for (float& c : v) {
        if (!ParseFloat(Token(&q, eol), &c)) {
          return absl::InvalidArgumentError(absl::StrCat(
              "cannot parse ", name, ":", line, ": bad vertex \"",
              absl::string_view(p, static_cast<size_t>(eol - p)), "\""));
        }
      }
      xyz.insert(xyz.end(), v, v + 3);
    } else if (kind == "f") {
      poly.clear();
      for (absl::string_view t = Token(&q, eol); !t.empty();
           t = Token(&q, eol)) {
        const size_t slash = t.find('/');
        const absl::string_view idx = t.substr(0, slash);
        int64_t i = 0;
        const auto r = std::from_chars(idx.data(), idx.data() + idx.size(), i);
        if (r.ec != std::errc() || r.ptr != idx.data() + idx.size() || i == 0) {
          return absl::InvalidArgumentError(
              absl::StrCat("cannot parse ", name, ":", line,
                           ": bad face index \"", t, "\""));
        }
        const int64_t nv = static_cast<int64_t>(xyz.size() / 3);
        poly.push_back(i > 0 ? i - 1 : nv + i);
      }
      if (poly.size() < 3) {
        return absl::InvalidArgumentError(
            absl::StrCat("cannot parse ", name, ":", line,
                         ": a face needs 3 or more vertices"));
      }
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        for (int64_t v : {poly[0], poly[k], poly[k + 1]}) {
          if (v < 0 || v > INT32_MAX) {
            return absl::InvalidArgumentError(absl::StrCat(
                "cannot parse ", name, ":", line, ": face index out of range"));
          }
          tri.push_back(static_cast<int32_t>(v));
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
  return m;
}

absl::string_view ObjToken(const char** p, const char* end) {
  while (*p < end && IsSpace(**p)) ++*p;
  const char* start = *p;
  while (*p < end && !IsSpace(**p)) ++*p;
  return absl::string_view(start, static_cast<size_t>(*p - start));
}

}  // namespace facetune
