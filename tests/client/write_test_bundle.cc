// write_test_bundle REPOSITORY NAME VERSION: writes tests/core/model's
// IctTestModel bundle (real ICT template, untrained generator, classes
// neutral, smile, jaw_open) as REPOSITORY/NAME/VERSION/model.ftb, for the
// end-to-end tests that start the real facetune-server binary. With
// FACETUNE_TEST_BUNDLE=path/model.ftb set, copies that bundle instead (e.g. a
// trained smoke bundle over the ICT template).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/model/bundle.h"
#include "tests/core/model/test_model.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s REPOSITORY NAME VERSION\n", argv[0]);
    return 2;
  }
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(argv[1]) / argv[2] / argv[3];
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    std::fprintf(stderr, "cannot create %s: %s\n", dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  const std::string path = (dir / "model.ftb").string();
  if (const char* bundle = std::getenv("FACETUNE_TEST_BUNDLE");
      bundle != nullptr && *bundle != '\0') {
    const std::string tmp = path + ".tmp";
    fs::copy_file(bundle, tmp, fs::copy_options::overwrite_existing, ec);
    if (!ec) fs::rename(tmp, path, ec);
    if (ec) {
      std::fprintf(stderr, "cannot copy %s: %s\n", bundle,
                   ec.message().c_str());
      return 1;
    }
  } else {
    const absl::Status s =
        facetune::WriteBundle(path, facetune::testing::IctTestModel().contents);
    if (!s.ok()) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(),
                   std::string(s.message()).c_str());
      return 1;
    }
  }
  std::printf("%s\n", path.c_str());
  return 0;
}
