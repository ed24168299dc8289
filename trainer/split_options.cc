#include "trainer/split_options.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace facetune::trainer {

std::string SplitPartName(SplitPart part) {
  return part == SplitPart::kTest ? "test" : "validation";
}

absl::StatusOr<SplitPart> ParseSplitPart(const std::string& name) {
  if (name == "test") return SplitPart::kTest;
  if (name == "val" || name == "validation") return SplitPart::kValidation;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown split \"", name, "\" (test or val)"));
}

const std::vector<int>& PartSubjects(const Split& split, SplitPart part) {
  return part == SplitPart::kTest ? split.test_subjects : split.val_subjects;
}

HeldOut SampleHeldOut(const Dataset& dataset, const SplitOptions& options) {
  HeldOut h;
  h.split = SplitBySubject(dataset, options.test_fraction, options.val_fraction,
                           options.split_seed);
  h.triplets = SampleTriplets(dataset, h.split.test_subjects, options.triplets);
  return h;
}

}  // namespace facetune::trainer
