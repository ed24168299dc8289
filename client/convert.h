// `facetune convert IN OUT`: converts a mesh between formats by extension.
#ifndef FACETUNE_CLIENT_CONVERT_H_
#define FACETUNE_CLIENT_CONVERT_H_

#include <string>

#include "absl/status/status.h"
#include "core/mesh/mesh_io.h"

namespace facetune {

struct ConvertOptions {
  std::string input;
  std::string output;
  WriteMeshOptions write;
  bool verbose = true;  // print a one-line summary to stdout
};

// Reads `input`, validates it, writes `output`. Errors name the file.
absl::Status RunConvert(const ConvertOptions& options);

}  // namespace facetune

#endif  // FACETUNE_CLIENT_CONVERT_H_
