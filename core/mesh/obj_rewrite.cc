#include "core/mesh/obj_rewrite.h"

#include <charconv>
#include <cstring>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/mesh/obj_reader.h"

namespace facetune {
namespace {

void AppendFloat(float x, std::string* out) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), x);
  out->append(buf, r.ptr);
}

}  // namespace

absl::StatusOr<std::string> ReplaceObjPositions(absl::string_view obj,
                                                const Positions& positions) {
  std::string out;
  out.reserve(obj.size() + obj.size() / 8);
  const char* p = obj.data();
  const char* const end = obj.data() + obj.size();
  int64_t v = 0, line = 0;
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(
        std::memchr(p, '\n', static_cast<size_t>(end - p)));
    if (eol == nullptr) eol = end;
    const char* q = p;
    if (ObjToken(&q, eol) != "v") {
      out.append(p, eol);
    } else {
      const char* first = nullptr;
      for (int k = 0; k < 3; ++k) {
        const absl::string_view t = ObjToken(&q, eol);
        if (t.empty()) {
          return absl::InvalidArgumentError(absl::StrCat(
              "OBJ line ", line, ": a vertex record needs three coordinates"));
        }
        if (k == 0) first = t.data();
      }
      if (v < positions.rows()) {
        out.append(p, first);
        for (int k = 0; k < 3; ++k) {
          if (k > 0) out.push_back(' ');
          AppendFloat(positions(v, k), &out);
        }
        out.append(q, eol);  // colours, a trailing '\r'
      }
      ++v;
    }
    if (eol < end) out.push_back('\n');
    p = eol + 1;
  }
  if (v != positions.rows()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the OBJ file has ", v, " vertex records, the mesh ",
                     positions.rows(), " vertices"));
  }
  return out;
}

}  // namespace facetune
