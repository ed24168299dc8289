// Test helpers for tests/server: a temporary model repository filled with
// tests/core/model's IctTestModel bundle (real ICT template, untrained
// generator; about 0.5 s to build once per process).
#ifndef FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
#define FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_

#include <cstdint>
#include <string>

namespace facetune::server::testing {

class TempRepository {
 public:
  TempRepository();   // a fresh directory under $TMPDIR (or /tmp)
  ~TempRepository();  // removes it
  TempRepository(const TempRepository&) = delete;
  TempRepository& operator=(const TempRepository&) = delete;

  const std::string& root() const { return root_; }
  // Writes the test bundle as <root>/<name>/<version>/model.ftb; returns the
  // file's path. Aborts on failure.
  std::string AddModel(const std::string& name, int64_t version);
  // Writes `bytes` to <root>/<relative_path>, creating directories.
  std::string AddFile(const std::string& relative_path,
                      const std::string& bytes);

 private:
  std::string root_;
};

}  // namespace facetune::server::testing

#endif  // FACETUNE_TESTS_SERVER_SERVER_TEST_UTIL_H_
