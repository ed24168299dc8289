// Which subjects `facetune-train eval` scores: the part (test or validation)
// of the split the bundle stores when the dataset is the one it was trained
// on (same DatasetFingerprint), refusing to score any of its training
// subjects there; the dataset's own split otherwise (docs/evaluation.md).
#ifndef FACETUNE_TRAINER_EVAL_SPLIT_H_
#define FACETUNE_TRAINER_EVAL_SPLIT_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/model/bundle.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

// What the command line asked for. Split values it did not give come from
// the bundle's stored split (from `split`'s defaults for a bundle without
// one).
struct EvalSplitRequest {
  SplitPart part = SplitPart::kTest;
  SplitOptions split;  // the flags' values (defaults where not given)
  bool test_fraction_given = false;
  bool val_fraction_given = false;
  bool split_seed_given = false;
};

struct EvalSplit {
  Split split;  // of the dataset scored
  SplitPart part = SplitPart::kTest;
  std::vector<int> subjects;  // the scored part, sorted
  // The split values used (the stored ones on the training dataset).
  double test_fraction = 0, val_fraction = 0;
  uint64_t seed = 0;
  bool stored = false;      // the bundle's own split of its training data
  std::string fingerprint;  // the dataset's DatasetFingerprint
  std::string description;  // one line: what is scored, and why
  std::vector<std::string> warnings;
};

// The subjects to score. With a stored split whose fingerprint matches
// `dataset`'s: its `part`, by subject id; FailedPrecondition naming the
// stored values and the training subjects it would score when a given split
// value differs from the stored one, InvalidArgument if a stored id is not in
// the dataset. With another dataset, or without a stored split (a warning):
// SplitBySubject of the request's values. InvalidArgument when the part has
// no subjects (validation of a split without one).
absl::StatusOr<EvalSplit> ResolveEvalSplit(
    const std::optional<BundleSplit>& stored, const Dataset& dataset,
    const EvalSplitRequest& request);

// The dataset in FaceScape layout at data_dir, read in the topology of
// `bundle`'s template (`threads` readers); InvalidArgument when its classes
// are not the bundle's. What eval, eval-rig and class-support score or fit.
absl::StatusOr<Dataset> LoadDatasetForBundle(const BundleContents& bundle,
                                             const std::string& data_dir,
                                             int threads);

// A bundle, the dataset it was trained on and the training subjects of the
// split it stores: what class-support and tune-rig fit on.
struct BundleTrainingSet {
  BundleContents bundle;
  Dataset dataset;
  std::vector<int> train_subjects;  // indices into dataset.subjects
};

// Reads the bundle at model_path and the dataset at data_dir (`threads`
// readers). FailedPrecondition when the bundle stores no split or data_dir
// is not the dataset it was trained on (its fingerprint differs); the
// reader's errors otherwise.
absl::StatusOr<BundleTrainingSet> LoadBundleTrainingSet(
    const std::string& model_path, const std::string& data_dir, int threads);

// The record of `split` of `dataset` (cut with `options`) a bundle stores.
BundleSplit ToBundleSplit(const Dataset& dataset, const SplitOptions& options,
                          const Split& split);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_SPLIT_H_
