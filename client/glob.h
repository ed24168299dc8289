// The mesh files named by `facetune batch --inputs`: a directory or a
// glob(3) pattern.
#ifndef FACETUNE_CLIENT_GLOB_H_
#define FACETUNE_CLIENT_GLOB_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace facetune::client {

// A directory: its regular files whose extension is a mesh format
// (core/mesh/mesh_io.h: .obj .ply .off .stl .drc), not recursing, sorted.
// Anything else is a glob(3) pattern: the regular files matching it, in
// glob's (sorted) order, whatever their extension. Empty when nothing
// matches. PermissionDenied when the directory cannot be listed,
// InvalidArgument when the pattern cannot be expanded.
absl::StatusOr<std::vector<std::string>> ListInputFiles(
    const std::string& dir_or_glob);

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_GLOB_H_
