#include "tests/testing/test_data.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "core/mesh/mesh_io.h"

namespace facetune::testing {

const Mesh& IctNeutral() {
  static const Mesh* mesh = [] {
    const std::string path = IctDataDir() + "/neutral.obj";
    auto m = ReadMesh(path);
    if (!m.ok()) {
      std::cerr << "cannot load the ICT template (set FACETUNE_DATA_DIR): "
                << m.status() << "\n";
      std::abort();
    }
    return new Mesh(*std::move(m));
  }();
  return *mesh;
}

const Mesh& IctSubdivided() {
  static const Mesh* mesh = new Mesh(SubdivideMidpoint(IctNeutral()));
  return *mesh;
}

std::string TempDir() {
  static const std::string dir = [] {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "facetune-test-XXXXXX")
            .string();
    if (mkdtemp(tmpl.data()) == nullptr) std::abort();
    return tmpl;
  }();
  return dir;
}

}  // namespace facetune::testing
