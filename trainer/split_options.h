// The held-out split and the transfer triplets scored on it, chosen the same
// way by synth, eval-baselines, train and eval: the same values give the same
// subjects and triplets in every subcommand.
#ifndef FACETUNE_TRAINER_SPLIT_OPTIONS_H_
#define FACETUNE_TRAINER_SPLIT_OPTIONS_H_

#include <cstdint>
#include <vector>

#include "core/data/dataset.h"
#include "core/eval/metrics.h"

namespace facetune::trainer {

struct SplitOptions {
  double test_fraction = 0.1;  // held-out subjects
  uint64_t split_seed = 7;
  TripletOptions triplets;  // drawn among the held-out subjects
};

struct HeldOut {
  Split split;
  std::vector<Triplet> triplets;
};

// SplitBySubject and SampleTriplets of `options` on `dataset`.
HeldOut SampleHeldOut(const Dataset& dataset, const SplitOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_SPLIT_OPTIONS_H_
