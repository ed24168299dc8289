#include "trainer/eval_split.h"

#include <algorithm>
#include <set>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

std::vector<std::string> Ids(const Dataset& ds, const std::vector<int>& idx) {
  std::vector<std::string> ids;
  ids.reserve(idx.size());
  for (int i : idx) ids.push_back(ds.subjects[i]);
  return ids;
}

absl::StatusOr<std::vector<int>> Indices(const Dataset& ds,
                                         const std::vector<std::string>& ids) {
  std::vector<int> idx;
  for (const std::string& id : ids) {
    const auto it = std::find(ds.subjects.begin(), ds.subjects.end(), id);
    if (it == ds.subjects.end()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "the bundle's stored split names subject \"", id,
          "\", which the dataset (of the same fingerprint) does not have"));
    }
    idx.push_back(static_cast<int>(it - ds.subjects.begin()));
  }
  std::sort(idx.begin(), idx.end());
  return idx;
}

// Up to 10 names, then how many more.
std::string NameList(const std::vector<std::string>& names) {
  constexpr size_t kShown = 10;
  if (names.size() <= kShown) return absl::StrJoin(names, ", ");
  const std::vector<std::string> head(names.begin(), names.begin() + kShown);
  return absl::StrCat(absl::StrJoin(head, ", "), " and ", names.size() - kShown,
                      " more");
}

std::string Flags(double test_fraction, double val_fraction, uint64_t seed) {
  return absl::StrFormat("--test-fraction %g --val-fraction %g --split-seed %d",
                         test_fraction, val_fraction, seed);
}

// The ids of `part` of `split` that are also in `trained`.
std::vector<std::string> Trained(const Dataset& ds, const Split& split,
                                 SplitPart part,
                                 const std::vector<std::string>& trained) {
  const std::set<std::string> t(trained.begin(), trained.end());
  std::vector<std::string> out;
  for (const std::string& id : Ids(ds, PartSubjects(split, part))) {
    if (t.count(id) > 0) out.push_back(id);
  }
  return out;
}

// On the training dataset: FailedPrecondition when a given split value
// differs from the stored one, naming the training subjects it would score.
absl::Status CheckStoredValues(const BundleSplit& stored, const Dataset& ds,
                               const EvalSplitRequest& request,
                               const EvalSplit& out) {
  const bool differs =
      (request.test_fraction_given &&
       request.split.test_fraction != stored.test_fraction) ||
      (request.val_fraction_given &&
       request.split.val_fraction != stored.val_fraction) ||
      (request.split_seed_given && request.split.split_seed != stored.seed);
  if (!differs) return absl::OkStatus();
  const Split asked =
      SplitBySubject(ds, out.test_fraction, out.val_fraction, out.seed);
  const std::vector<std::string> trained =
      Trained(ds, asked, request.part, stored.train_subjects);
  const std::string part = SplitPartName(request.part);
  std::string why = trained.empty()
                        ? absl::StrCat("its subjects are not the ", part,
                                       " subjects the bundle stores")
                        : absl::StrCat("it would score ", trained.size(),
                                       " subject(s) the bundle trained on: ",
                                       NameList(trained));
  return absl::FailedPreconditionError(absl::StrCat(
      "refusing to score the ", part, " split of ",
      Flags(out.test_fraction, out.val_fraction, out.seed),
      " on the dataset the bundle was trained on (fingerprint ",
      out.fingerprint, "): ", why, ". The bundle's split is ",
      Flags(stored.test_fraction, stored.val_fraction, stored.seed),
      "; leave the split flags out (or give these values) to score its ", part,
      " subjects"));
}

}  // namespace

absl::StatusOr<EvalSplit> ResolveEvalSplit(
    const std::optional<BundleSplit>& stored, const Dataset& ds,
    const EvalSplitRequest& request) {
  EvalSplit out;
  out.part = request.part;
  out.fingerprint = DatasetFingerprint(ds);
  out.test_fraction = request.split.test_fraction;
  out.val_fraction = request.split.val_fraction;
  out.seed = request.split.split_seed;
  if (stored) {
    if (!request.test_fraction_given) out.test_fraction = stored->test_fraction;
    if (!request.val_fraction_given) out.val_fraction = stored->val_fraction;
    if (!request.split_seed_given) out.seed = stored->seed;
  }
  out.stored = stored && stored->dataset_fingerprint == out.fingerprint;
  if (out.stored) {
    RETURN_IF_ERROR(CheckStoredValues(*stored, ds, request, out));
    ASSIGN_OR_RETURN(out.split.train_subjects,
                     Indices(ds, stored->train_subjects));
    ASSIGN_OR_RETURN(out.split.val_subjects, Indices(ds, stored->val_subjects));
    ASSIGN_OR_RETURN(out.split.test_subjects,
                     Indices(ds, stored->test_subjects));
  } else {
    out.split =
        SplitBySubject(ds, out.test_fraction, out.val_fraction, out.seed);
  }
  out.subjects = PartSubjects(out.split, out.part);
  const std::string part = SplitPartName(out.part);
  const std::string values = absl::StrFormat(
      "%d of %d subjects (test fraction %g, validation fraction %g, split seed "
      "%d)",
      out.subjects.size(), ds.subjects.size(), out.test_fraction,
      out.val_fraction, out.seed);
  if (out.subjects.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the ", part, " split has no subjects: ", values));
  }
  if (out.stored) {
    out.description =
        absl::StrCat("scoring the ", part, " split the bundle stores: ", values,
                     "; the dataset is the one it was trained on (fingerprint ",
                     out.fingerprint, ")");
  } else if (stored) {
    out.description = absl::StrCat(
        "scoring this dataset's own ", part, " split: ", values,
        "; its fingerprint ", out.fingerprint,
        " differs from the bundle's training data (",
        stored->dataset_fingerprint, "), so the stored split does not apply");
    const std::vector<std::string> same_ids =
        Trained(ds, out.split, out.part, stored->train_subjects);
    if (!same_ids.empty()) {
      out.warnings.push_back(absl::StrCat(
          same_ids.size(), " scored subject(s) have the ids of subjects the ",
          "bundle trained on (", NameList(same_ids),
          "): if this dataset derives from its training data (the same "
          "identities), they are not held out"));
    }
  } else {
    out.description =
        absl::StrCat("scoring the ", part, " split: ", values,
                     " (dataset fingerprint ", out.fingerprint, ")");
    out.warnings.push_back(
        "the bundle stores no training split (written before bundles stored "
        "one): eval cannot check that it did not train on these subjects");
  }
  return out;
}

BundleSplit ToBundleSplit(const Dataset& dataset, const SplitOptions& options,
                          const Split& split) {
  BundleSplit s;
  s.test_fraction = options.test_fraction;
  s.val_fraction = options.val_fraction;
  s.seed = options.split_seed;
  s.train_subjects = Ids(dataset, split.train_subjects);
  s.val_subjects = Ids(dataset, split.val_subjects);
  s.test_subjects = Ids(dataset, split.test_subjects);
  s.dataset_fingerprint = DatasetFingerprint(dataset);
  return s;
}

absl::StatusOr<Dataset> LoadDatasetForBundle(const BundleContents& bundle,
                                             const std::string& data_dir,
                                             int threads) {
  FaceScapeOptions load;
  load.threads = threads;
  load.topology = &bundle.template_mesh;
  ASSIGN_OR_RETURN(Dataset dataset, LoadFaceScape(data_dir, load));
  if (dataset.expressions != bundle.expressions) {
    return absl::InvalidArgumentError(
        "the dataset's expression classes differ from the model's");
  }
  return dataset;
}

absl::StatusOr<BundleTrainingSet> LoadBundleTrainingSet(
    const std::string& model_path, const std::string& data_dir, int threads) {
  BundleTrainingSet t;
  ASSIGN_OR_RETURN(t.bundle, ReadBundle(model_path));
  if (!t.bundle.split) {
    return absl::FailedPreconditionError(
        "the bundle stores no split: its training subjects are unknown");
  }
  ASSIGN_OR_RETURN(t.dataset,
                   LoadDatasetForBundle(t.bundle, data_dir, threads));
  ASSIGN_OR_RETURN(
      const EvalSplit split,
      ResolveEvalSplit(t.bundle.split, t.dataset, EvalSplitRequest{}));
  if (!split.stored) {
    return absl::FailedPreconditionError(absl::StrCat(
        data_dir, " is not the dataset the bundle was trained on (",
        split.description, ")"));
  }
  t.train_subjects = split.split.train_subjects;
  return t;
}

}  // namespace facetune::trainer
