#include "client/convert.h"

#include <filesystem>
#include <iostream>

#include "core/util/status_macros.h"

namespace facetune {

absl::Status RunConvert(const ConvertOptions& options) {
  ReadMeshOptions read;
  read.validate.reject_degenerate_faces = false;
  ASSIGN_OR_RETURN(const Mesh mesh, ReadMesh(options.input, read));
  RETURN_IF_ERROR(WriteMesh(options.output, mesh, options.write));
  if (options.verbose) {
    std::error_code ec;
    const auto in_bytes = std::filesystem::file_size(options.input, ec);
    const auto out_bytes = std::filesystem::file_size(options.output, ec);
    std::cout << options.input << " (" << in_bytes << " bytes) -> "
              << options.output << " (" << out_bytes
              << " bytes): " << mesh.num_vertices() << " vertices, "
              << mesh.num_faces() << " triangles\n";
  }
  return absl::OkStatus();
}

}  // namespace facetune
