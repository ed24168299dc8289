#include "tests/server/server_test_util.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/model/bundle.h"
#include "tests/core/model/test_model.h"

namespace facetune::server::testing {

namespace fs = std::filesystem;

TempRepository::TempRepository() {
  const char* tmp = std::getenv("TMPDIR");
  std::string tmpl = std::string(tmp != nullptr ? tmp : "/tmp") +
                     "/facetune-server-test-XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (mkdtemp(buf.data()) == nullptr) {
    std::perror("mkdtemp");
    std::abort();
  }
  root_ = buf.data();
}

TempRepository::~TempRepository() {
  std::error_code ec;
  fs::remove_all(root_, ec);
}

std::string TempRepository::AddModel(const std::string& name, int64_t version) {
  const fs::path dir = fs::path(root_) / name / std::to_string(version);
  fs::create_directories(dir);
  const std::string path = (dir / "model.ftb").string();
  const absl::Status s =
      WriteBundle(path, facetune::testing::IctTestModel().contents);
  if (!s.ok()) {
    std::fprintf(stderr, "WriteBundle %s: %s\n", path.c_str(),
                 std::string(s.message()).c_str());
    std::abort();
  }
  return path;
}

std::string TempRepository::AddFile(const std::string& relative_path,
                                    const std::string& bytes) {
  const fs::path path = fs::path(root_) / relative_path;
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  return path.string();
}

}  // namespace facetune::server::testing
