#include "client/live_link_csv.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/data/arkit_names.h"

namespace facetune::client {
namespace {

// Head and eye rotations: recorded, not blendshapes.
bool IsRotation(const std::string& name) {
  for (const char* prefix : {"Head", "LeftEye", "RightEye"}) {
    if (name.rfind(prefix, 0) == 0) return true;
  }
  return false;
}

}  // namespace

absl::StatusOr<WeightTake> ReadLiveLinkCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  }
  std::string line;
  if (!std::getline(in, line)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": empty file"));
  }
  const std::vector<std::string> header =
      absl::StrSplit(absl::StripAsciiWhitespace(line), ',');
  if (header.empty() || header[0] != "Timecode") {
    return absl::InvalidArgumentError(absl::StrCat(
        path, ":1: the first column must be Timecode (a Live Link Face CSV)"));
  }
  WeightTake take;
  std::vector<size_t> columns;  // of the blendshapes
  const std::vector<std::string>& arkit = ArkitBlendshapeNames();
  for (size_t c = 1; c < header.size(); ++c) {
    std::string name(absl::StripAsciiWhitespace(header[c]));
    if (name == "BlendShapeCount" || IsRotation(name)) continue;
    if (!name.empty()) name[0] = std::tolower(name[0]);
    if (std::find(arkit.begin(), arkit.end(), name) == arkit.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":1: column ", c + 1, " '", header[c],
                       "' is not an ARKit blendshape name (nor Timecode, "
                       "BlendShapeCount or a head or eye rotation)"));
    }
    take.names.push_back(name);
    columns.push_back(c);
  }
  for (int number = 2; std::getline(in, line); ++number) {
    const absl::string_view row = absl::StripAsciiWhitespace(line);
    if (row.empty()) continue;
    const std::vector<std::string> cells = absl::StrSplit(row, ',');
    if (cells.size() != header.size()) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":", number, ": ", cells.size(),
                       " columns; the header has ", header.size()));
    }
    std::vector<float> w;
    w.reserve(columns.size());
    for (const size_t c : columns) {
      float v = 0;
      if (!absl::SimpleAtof(absl::StripAsciiWhitespace(cells[c]), &v) ||
          !std::isfinite(v)) {
        return absl::InvalidArgumentError(
            absl::StrCat(path, ":", number, ": column ", c + 1, " (", header[c],
                         "): '", cells[c], "' is not a number"));
      }
      w.push_back(v);
    }
    take.timecodes.push_back(cells[0]);
    take.weights.push_back(std::move(w));
  }
  if (take.weights.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": no frames"));
  }
  return take;
}

}  // namespace facetune::client
