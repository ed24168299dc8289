// Where tests and benchmarks find ../shared/data/ict-face: the environment
// variable FACETUNE_DATA_DIR, else the directory configured at build time.
#ifndef FACETUNE_TESTS_TESTING_TEST_DATA_H_
#define FACETUNE_TESTS_TESTING_TEST_DATA_H_

#include <cstdlib>
#include <string>

#include "core/mesh/mesh.h"

namespace facetune::testing {

inline std::string IctDataDir() {
  if (const char* env = std::getenv("FACETUNE_DATA_DIR"); env && *env) {
    return env;
  }
#ifdef FACETUNE_DEFAULT_DATA_DIR
  return FACETUNE_DEFAULT_DATA_DIR;
#else
  return "../shared/data/ict-face";
#endif
}

// ICT template (6,706 vertices, 13,120 triangles); aborts the test binary
// with a clear message if the data is missing.
const Mesh& IctNeutral();
// The ICT template after one step of midpoint subdivision (~26k vertices).
const Mesh& IctSubdivided();
// A fresh temporary directory for this process.
std::string TempDir();

}  // namespace facetune::testing

#endif  // FACETUNE_TESTS_TESTING_TEST_DATA_H_
