#include "trainer/split_options.h"

namespace facetune::trainer {

HeldOut SampleHeldOut(const Dataset& dataset, const SplitOptions& options) {
  HeldOut h;
  h.split = SplitBySubject(dataset, options.test_fraction, options.split_seed);
  h.triplets = SampleTriplets(dataset, h.split.test_subjects, options.triplets);
  return h;
}

}  // namespace facetune::trainer
