// The split by subject (train / validation / test) and the transfer triplets
// scored on it, chosen the same way by synth, eval-baselines, train and eval:
// the same values give the same subjects and triplets in every subcommand.
#ifndef FACETUNE_TRAINER_SPLIT_OPTIONS_H_
#define FACETUNE_TRAINER_SPLIT_OPTIONS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/eval/metrics.h"

namespace facetune::trainer {

struct SplitOptions {
  double test_fraction = 0.1;  // test subjects (scored once per bundle)
  // Validation subjects (what training evaluates and every choice is made
  // on), drawn after the test subjects: the test part does not depend on it.
  double val_fraction = 0.1;
  uint64_t split_seed = 7;
  TripletOptions triplets;  // drawn among the scored subjects
};

// The part of a split a command scores.
enum class SplitPart { kTest, kValidation };

// "test" or "validation".
std::string SplitPartName(SplitPart part);
// "test" or "val" (the --split flag's values) -> the part; InvalidArgument
// for anything else.
absl::StatusOr<SplitPart> ParseSplitPart(const std::string& name);
// The subjects of `part`.
const std::vector<int>& PartSubjects(const Split& split, SplitPart part);

struct HeldOut {
  Split split;
  std::vector<Triplet> triplets;  // over the test subjects
};

// SplitBySubject (train / validation / test) and SampleTriplets over the
// test subjects of `options` on `dataset`.
HeldOut SampleHeldOut(const Dataset& dataset, const SplitOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_SPLIT_OPTIONS_H_
