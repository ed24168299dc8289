#include "core/mesh/text_precheck.h"

#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace facetune {
namespace {

absl::Status Bad(const std::string& path, absl::string_view what) {
  return absl::InvalidArgumentError(
      absl::StrCat("cannot parse ", path, ": ", what));
}

int PlyTypeBytes(absl::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" ||
      t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

absl::StatusOr<int64_t> PrecheckPly(const std::string& path,
                                    int64_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  if (!std::getline(in, line) || absl::StripAsciiWhitespace(line) != "ply") {
    return Bad(path, "not a PLY file (first line is not \"ply\")");
  }
  bool binary = false;
  int64_t header_bytes = static_cast<int64_t>(line.size()) + 1;
  // Minimum bytes of all declared elements.
  int64_t min_bytes = 0;
  int64_t count = 0;
  int64_t record_bytes = 0;
  int lines = 0;
  int64_t vertex_count = -1;
  bool in_vertex = false;
  auto close_element = [&]() {
    if (in_vertex) vertex_count = count;
    min_bytes += count * (binary ? record_bytes : 2);
    count = 0;
    record_bytes = 0;
  };
  bool ended = false;
  while (std::getline(in, line)) {
    header_bytes += static_cast<int64_t>(line.size()) + 1;
    if (++lines > 10000 || header_bytes > (1 << 20)) {
      return Bad(path, "PLY header is longer than 1 MiB");
    }
    const std::vector<absl::string_view> w = absl::StrSplit(
        absl::StripAsciiWhitespace(line), ' ', absl::SkipEmpty());
    if (w.empty()) continue;
    if (w[0] == "format" && w.size() >= 2) {
      binary = w[1] != "ascii";
    } else if (w[0] == "element" && w.size() >= 3) {
      close_element();
      if (!absl::SimpleAtoi(w[2], &count) || count < 0) {
        return Bad(path, absl::StrCat("PLY element \"", w[1],
                                      "\" has bad count \"", w[2], "\""));
      }
      in_vertex = w[1] == "vertex";
    } else if (w[0] == "property" && w.size() >= 3) {
      if (w[1] == "list" && w.size() >= 5) {
        // count byte(s) plus at least one index of the item type.
        record_bytes += PlyTypeBytes(w[2]) + PlyTypeBytes(w[3]);
      } else {
        record_bytes += PlyTypeBytes(w[1]);
      }
    } else if (w[0] == "end_header") {
      ended = true;
      break;
    }
  }
  if (!ended) return Bad(path, "PLY header has no end_header");
  close_element();
  if (header_bytes + min_bytes > file_bytes) {
    return Bad(path,
               absl::StrCat("PLY header declares elements needing at least ",
                            min_bytes, " bytes but the file has ",
                            file_bytes - header_bytes,
                            " after the header "
                            "(truncated file or bad counts)"));
  }
  return vertex_count < 0 ? 0 : vertex_count;
}

absl::StatusOr<int64_t> PrecheckOff(const std::string& path,
                                    int64_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::string tok;
  if (!(in >> tok) || tok.find("OFF") == std::string::npos) {
    return Bad(path, "not an OFF file (no OFF keyword)");
  }
  if (tok.find("BINARY") != std::string::npos) {
    return Bad(path, "binary OFF is not supported; use ASCII OFF");
  }
  int64_t nv = -1, nf = -1, ne = -1;
  if (!(in >> nv >> nf >> ne) || nv < 0 || nf < 0) {
    return Bad(path, "OFF header needs \"<vertices> <faces> <edges>\"");
  }
  // Each vertex needs at least "0 0 0\n" (6 bytes), each face "3 0 1 2\n".
  if (nv * 6 + nf * 8 > file_bytes) {
    return Bad(path, absl::StrCat("OFF header declares ", nv, " vertices and ",
                                  nf, " faces, more than a ", file_bytes,
                                  "-byte file can hold (truncated file?)"));
  }
  return nv;
}

absl::StatusOr<int64_t> PrecheckStl(const std::string& path,
                                    int64_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  char head[84] = {};
  in.read(head, 84);
  const bool ascii = in.gcount() >= 5 && std::string(head, 5) == "solid";
  if (file_bytes >= 84) {
    uint32_t n = 0;
    std::memcpy(&n, head + 80, 4);
    if (84 + 50 * static_cast<int64_t>(n) == file_bytes) return -1;
  }
  if (!ascii) {
    return Bad(path,
               "binary STL size does not match its triangle count "
               "(truncated file?) and it is not ASCII STL");
  }
  return -1;
}

}  // namespace

absl::StatusOr<int64_t> PrecheckMeshFile(const std::string& path,
                                         MeshFormat format,
                                         int64_t file_bytes) {
  switch (format) {
    case MeshFormat::kPly:
      return PrecheckPly(path, file_bytes);
    case MeshFormat::kOff:
      return PrecheckOff(path, file_bytes);
    case MeshFormat::kStl:
      return PrecheckStl(path, file_bytes);
    default:
      return -1;
  }
}

}  // namespace facetune
