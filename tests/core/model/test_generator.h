// The in-memory Generator behind IctTestModel() (test_model.h), for
// comparing a FaceModel's outputs with the module it was saved from.
#ifndef FACETUNE_TESTS_CORE_MODEL_TEST_GENERATOR_H_
#define FACETUNE_TESTS_CORE_MODEL_TEST_GENERATOR_H_

#include "core/nn/facetune_gan.h"

namespace facetune::testing {

// The module whose torch::save bytes are IctTestModel().contents
// .generator_weights (eval mode). Use under torch::InferenceMode only.
Generator IctTestGenerator();

}  // namespace facetune::testing

#endif  // FACETUNE_TESTS_CORE_MODEL_TEST_GENERATOR_H_
