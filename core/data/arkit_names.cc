#include "core/data/arkit_names.h"

#include <algorithm>
#include <map>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace facetune {
namespace {

// ICT name (or names, summed) of an ARKit name: "xLeft" <- "x_L".
std::vector<std::string> IctSources(const std::string& arkit) {
  // Sideways motions of one part, named alike in both.
  if (arkit == "jawLeft" || arkit == "jawRight" || arkit == "mouthLeft" ||
      arkit == "mouthRight") {
    return {arkit};
  }
  if (arkit == "browInnerUp" || arkit == "cheekPuff") {
    return {arkit + "_L", arkit + "_R"};
  }
  for (const char* side : {"Left", "Right"}) {
    const std::string s = side;
    if (arkit.size() > s.size() &&
        arkit.compare(arkit.size() - s.size(), s.size(), s) == 0) {
      return {arkit.substr(0, arkit.size() - s.size()) +
              (s == "Left" ? "_L" : "_R")};
    }
  }
  return {arkit};
}

}  // namespace

const std::vector<std::string>& ArkitBlendshapeNames() {
  static const auto* names = new std::vector<std::string>{
      "eyeBlinkLeft",      "eyeLookDownLeft",    "eyeLookInLeft",
      "eyeLookOutLeft",    "eyeLookUpLeft",      "eyeSquintLeft",
      "eyeWideLeft",       "eyeBlinkRight",      "eyeLookDownRight",
      "eyeLookInRight",    "eyeLookOutRight",    "eyeLookUpRight",
      "eyeSquintRight",    "eyeWideRight",       "jawForward",
      "jawLeft",           "jawRight",           "jawOpen",
      "mouthClose",        "mouthFunnel",        "mouthPucker",
      "mouthLeft",         "mouthRight",         "mouthSmileLeft",
      "mouthSmileRight",   "mouthFrownLeft",     "mouthFrownRight",
      "mouthDimpleLeft",   "mouthDimpleRight",   "mouthStretchLeft",
      "mouthStretchRight", "mouthRollLower",     "mouthRollUpper",
      "mouthShrugLower",   "mouthShrugUpper",    "mouthPressLeft",
      "mouthPressRight",   "mouthLowerDownLeft", "mouthLowerDownRight",
      "mouthUpperUpLeft",  "mouthUpperUpRight",  "browDownLeft",
      "browDownRight",     "browInnerUp",        "browOuterUpLeft",
      "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",
      "cheekSquintRight",  "noseSneerLeft",      "noseSneerRight",
      "tongueOut"};
  return *names;
}

std::string ArkitNameOfIct(const std::string& ict) {
  const std::vector<std::string>& known = IctExpressionNames();
  if (std::find(known.begin(), known.end(), ict) == known.end()) return "";
  for (const std::string& arkit : ArkitBlendshapeNames()) {
    for (const std::string& source : IctSources(arkit)) {
      if (source == ict) return arkit;
    }
  }
  return "";
}

const std::vector<std::string>& ArkitNamesWithoutIctShape() {
  static const auto* names = new std::vector<std::string>{"tongueOut"};
  return *names;
}

const std::vector<std::string>& IctExpressionNames() {
  static const auto* names = [] {
    auto* out = new std::vector<std::string>;
    for (const std::string& a : ArkitBlendshapeNames()) {
      if (a == "tongueOut") continue;
      for (std::string& s : IctSources(a)) out->push_back(std::move(s));
    }
    return out;
  }();
  return *names;
}

absl::StatusOr<std::vector<RigShape>> IctRigToArkit(
    const Positions& neutral, const std::vector<RigShape>& shapes) {
  std::map<std::string, const Positions*> by_name;
  for (const RigShape& s : shapes) by_name[s.name] = &s.positions;
  std::vector<std::string> missing;
  for (const std::string& n : IctExpressionNames()) {
    const auto it = by_name.find(n);
    if (it == by_name.end()) {
      missing.push_back(n);
    } else if (it->second->rows() != neutral.rows()) {
      return absl::InvalidArgumentError(
          absl::StrCat("shape ", n, " has ", it->second->rows(),
                       " vertices, the neutral ", neutral.rows()));
    }
  }
  if (!missing.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("an ARKit rig needs ICT's 53 shapes; missing ",
                     missing.size(), ": ", absl::StrJoin(missing, ", ")));
  }
  std::vector<RigShape> out;
  for (const std::string& a : ArkitBlendshapeNames()) {
    if (a == "tongueOut") continue;
    Positions p = neutral;
    for (const std::string& s : IctSources(a)) p += *by_name[s] - neutral;
    out.push_back({a, std::move(p)});
  }
  return out;
}

}  // namespace facetune
