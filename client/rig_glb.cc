#include "client/rig_glb.h"

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace facetune::client {

bool IsGlbPath(const std::string& path) {
  return absl::EndsWith(absl::AsciiStrToLower(path), ".glb");
}

absl::Status SetGlbOptions(const RigCommand& command, v1::GlbOptions* glb) {
  if (command.names == "arkit") {
    glb->set_names(v1::GlbOptions::NAMES_ARKIT);
  } else if (command.names != "model") {
    return absl::InvalidArgumentError(absl::StrCat(
        "names must be \"model\" or \"arkit\", not \"", command.names, "\""));
  }
  glb->set_float_positions(!command.quantize);
  glb->set_meshopt(command.meshopt);
  return absl::OkStatus();
}

}  // namespace facetune::client
