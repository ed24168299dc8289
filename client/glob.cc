#include "client/glob.h"

#include <glob.h>

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/mesh_io.h"

namespace facetune::client {
namespace {

namespace fs = std::filesystem;

bool IsMeshFile(const fs::path& path) {
  return MeshFormatFromPath(path.string()).ok();
}

}  // namespace

absl::StatusOr<std::vector<std::string>> ListInputFiles(
    const std::string& dir_or_glob) {
  std::vector<std::string> inputs;
  std::error_code ec;
  if (fs::is_directory(dir_or_glob, ec)) {
    for (const auto& entry : fs::directory_iterator(dir_or_glob, ec)) {
      if (entry.is_regular_file(ec) && IsMeshFile(entry.path())) {
        inputs.push_back(entry.path().string());
      }
    }
    if (ec) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot list ", dir_or_glob, ": ", ec.message()));
    }
    std::sort(inputs.begin(), inputs.end());
    return inputs;
  }
  glob_t g{};
  const int rc = glob(dir_or_glob.c_str(), 0, nullptr, &g);
  if (rc == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) {
      if (fs::is_regular_file(g.gl_pathv[i], ec)) {
        inputs.emplace_back(g.gl_pathv[i]);
      }
    }
  }
  globfree(&g);
  if (rc != 0 && rc != GLOB_NOMATCH) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot expand ", dir_or_glob));
  }
  return inputs;
}

}  // namespace facetune::client
