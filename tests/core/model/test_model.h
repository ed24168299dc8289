// A small but real model bundle for tests and benchmarks: the ICT template's
// CoMA hierarchy (4 levels, factor 4) and spirals (length 9), an untrained
// Generator with the default architecture built after torch::manual_seed(7),
// normalization statistics of `faces`, three expression classes with fixed
// style codes, and the generator's weights from torch::save.
//
// No libtorch in this header (test_generator.h has the module itself).
#ifndef FACETUNE_TESTS_CORE_MODEL_TEST_MODEL_H_
#define FACETUNE_TESTS_CORE_MODEL_TEST_MODEL_H_

#include <vector>

#include "core/mesh/mesh.h"
#include "core/model/bundle.h"

namespace facetune::testing {

struct TestModel {
  BundleContents contents;       // name "test-ict", version 3
  std::vector<Positions> faces;  // 8 faces [6706, 3] mm: the template plus
                                 // smooth deformations, all distinct
};

// Built once per process (about 0.5 s); aborts with a message on failure.
const TestModel& IctTestModel();

}  // namespace facetune::testing

#endif  // FACETUNE_TESTS_CORE_MODEL_TEST_MODEL_H_
