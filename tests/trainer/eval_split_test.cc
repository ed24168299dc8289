#include "trainer/eval_split.h"

#include <algorithm>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace facetune::trainer {
namespace {

using ::testing::HasSubstr;

// `n` subjects, a neutral and a smile each, of a 4-vertex face.
Dataset Subjects(int n) {
  Dataset ds;
  ds.topology.positions = Positions::Zero(4, 3);
  ds.topology.triangles.resize(1, 3);
  ds.topology.triangles << 0, 1, 2;
  ds.expressions = {"neutral", "smile"};
  for (int s = 0; s < n; ++s) {
    ds.subjects.push_back(absl::StrFormat("subject_%04d", s));
    for (int e = 0; e < 2; ++e) {
      FaceSample x;
      x.subject = s;
      x.expression = e;
      x.positions = Positions::Constant(4, 3, static_cast<float>(s + 0.1 * e));
      ds.samples.push_back(x);
    }
  }
  return ds;
}

SplitOptions Stored() {
  SplitOptions o;
  o.test_fraction = 0.25;
  o.val_fraction = 0.1;
  o.split_seed = 7;
  return o;
}

// The bundle's record of the stored split of `ds`.
BundleSplit Record(const Dataset& ds) {
  const SplitOptions o = Stored();
  return ToBundleSplit(
      ds, o, SplitBySubject(ds, o.test_fraction, o.val_fraction, o.split_seed));
}

std::vector<std::string> Ids(const Dataset& ds, const std::vector<int>& idx) {
  std::vector<std::string> ids;
  for (int i : idx) ids.push_back(ds.subjects[i]);
  return ids;
}

TEST(EvalSplitTest, RecordHoldsTheSplitAndTheFingerprint) {
  const Dataset ds = Subjects(20);
  const BundleSplit r = Record(ds);
  const Split s = SplitBySubject(ds, 0.25, 0.1, 7);
  EXPECT_EQ(r.test_fraction, 0.25);
  EXPECT_EQ(r.val_fraction, 0.1);
  EXPECT_EQ(r.seed, 7u);
  EXPECT_EQ(r.train_subjects, Ids(ds, s.train_subjects));
  EXPECT_EQ(r.val_subjects, Ids(ds, s.val_subjects));
  EXPECT_EQ(r.test_subjects, Ids(ds, s.test_subjects));
  EXPECT_EQ(r.test_subjects.size(), 5u);
  EXPECT_EQ(r.val_subjects.size(), 2u);
  EXPECT_EQ(r.dataset_fingerprint, DatasetFingerprint(ds));
}

TEST(EvalSplitTest, TrainingDataScoresTheStoredPart) {
  const Dataset ds = Subjects(20);
  const BundleSplit r = Record(ds);
  EvalSplitRequest request;  // no split flag given: the defaults differ
  request.split.test_fraction = 0.1;
  request.split.split_seed = 99;
  absl::StatusOr<EvalSplit> e = ResolveEvalSplit(r, ds, request);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_TRUE(e->stored);
  EXPECT_EQ(Ids(ds, e->subjects), r.test_subjects);
  EXPECT_EQ(Ids(ds, e->split.train_subjects), r.train_subjects);
  EXPECT_EQ(e->test_fraction, 0.25);
  EXPECT_EQ(e->seed, 7u);
  EXPECT_EQ(e->fingerprint, r.dataset_fingerprint);
  EXPECT_THAT(e->description, HasSubstr("scoring the test split the bundle "
                                        "stores: 5 of 20 subjects"));
  EXPECT_TRUE(e->warnings.empty());

  request.part = SplitPart::kValidation;
  e = ResolveEvalSplit(r, ds, request);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_EQ(Ids(ds, e->subjects), r.val_subjects);
  EXPECT_THAT(e->description, HasSubstr("validation split"));

  // Giving the stored values is fine.
  request.part = SplitPart::kTest;
  request.split = Stored();
  request.test_fraction_given = request.split_seed_given = true;
  request.val_fraction_given = true;
  e = ResolveEvalSplit(r, ds, request);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_EQ(Ids(ds, e->subjects), r.test_subjects);
}

TEST(EvalSplitTest, OtherSplitOfTheTrainingDataIsRefusedNamingSubjects) {
  const Dataset ds = Subjects(20);
  const BundleSplit r = Record(ds);
  EvalSplitRequest request;
  request.split = Stored();
  request.split.split_seed = 8;
  request.split_seed_given = true;
  const absl::StatusOr<EvalSplit> e = ResolveEvalSplit(r, ds, request);
  ASSERT_EQ(e.status().code(), absl::StatusCode::kFailedPrecondition)
      << e.status();
  // The subjects seed 8 would test that the bundle trained on, by name.
  const Split other = SplitBySubject(ds, 0.25, 0.1, 8);
  const std::set<std::string> train(r.train_subjects.begin(),
                                    r.train_subjects.end());
  int named = 0;
  for (const std::string& id : Ids(ds, other.test_subjects)) {
    if (train.count(id) == 0) continue;
    EXPECT_THAT(e.status().message(), HasSubstr(id));
    ++named;
  }
  ASSERT_GT(named, 0);
  const std::string message(e.status().message());
  EXPECT_THAT(message, HasSubstr(absl::StrFormat(
                           "it would score %d subject(s) the bundle trained "
                           "on",
                           named)));
  EXPECT_THAT(message, HasSubstr("--split-seed 8 on the dataset the bundle was "
                                 "trained on"));
  EXPECT_THAT(message, HasSubstr("The bundle's split is --test-fraction 0.25 "
                                 "--val-fraction 0.1 --split-seed 7"));

  // Another test fraction too, even one that scores no training subject (a
  // subset of the stored test subjects).
  request = EvalSplitRequest();
  request.split = Stored();
  request.split.test_fraction = 0.05;
  request.test_fraction_given = true;
  const absl::StatusOr<EvalSplit> smaller = ResolveEvalSplit(r, ds, request);
  ASSERT_EQ(smaller.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(smaller.status().message(),
              HasSubstr("its subjects are not the test subjects the bundle "
                        "stores"));
}

TEST(EvalSplitTest, OtherDatasetScoresItsOwnSplitAndSaysSo) {
  const Dataset ds = Subjects(20);
  const BundleSplit r = Record(ds);
  Dataset other = ds;
  other.samples[5].positions(1, 1) += 0.5f;  // a derived set: same ids
  EvalSplitRequest request;
  absl::StatusOr<EvalSplit> e = ResolveEvalSplit(r, other, request);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_FALSE(e->stored);
  EXPECT_NE(e->fingerprint, r.dataset_fingerprint);
  // The stored values apply where no flag is given: the same subject ids.
  EXPECT_EQ(Ids(other, e->subjects), r.test_subjects);
  EXPECT_THAT(e->description, HasSubstr("scoring this dataset's own test "
                                        "split"));
  EXPECT_THAT(e->description, HasSubstr("differs from the bundle's training "
                                        "data"));
  EXPECT_TRUE(e->warnings.empty());

  // Another seed is allowed there, with a warning when it scores subjects
  // of the ids the bundle trained on.
  request.split.split_seed = 8;
  request.split_seed_given = true;
  e = ResolveEvalSplit(r, other, request);
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_EQ(e->warnings.size(), 1u);
  EXPECT_THAT(e->warnings[0], HasSubstr("have the ids of subjects the bundle "
                                        "trained on"));

  // A smaller dataset: its own split of the stored fractions.
  const Dataset fresh = Subjects(12);
  e = ResolveEvalSplit(r, fresh, EvalSplitRequest());
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_FALSE(e->stored);
  EXPECT_EQ(e->subjects.size(), 3u);  // the stored fraction 0.25 of 12
}

TEST(EvalSplitTest, BundleWithoutSplitWarns) {
  const Dataset ds = Subjects(20);
  EvalSplitRequest request;  // defaults: 0.1, 0.1, seed 7
  const absl::StatusOr<EvalSplit> e =
      ResolveEvalSplit(std::nullopt, ds, request);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_FALSE(e->stored);
  EXPECT_EQ(e->subjects, SplitBySubject(ds, 0.1, 7).test_subjects);
  ASSERT_EQ(e->warnings.size(), 1u);
  EXPECT_THAT(e->warnings[0], HasSubstr("stores no training split"));
  EXPECT_THAT(e->description, HasSubstr(e->fingerprint));
}

TEST(EvalSplitTest, EmptyPartAndUnknownIdsAreErrors) {
  const Dataset ds = Subjects(20);
  BundleSplit r = Record(ds);
  r.train_subjects.insert(r.train_subjects.end(), r.val_subjects.begin(),
                          r.val_subjects.end());
  r.val_subjects.clear();
  r.val_fraction = 0;
  EvalSplitRequest request;
  request.part = SplitPart::kValidation;
  absl::StatusOr<EvalSplit> e = ResolveEvalSplit(r, ds, request);
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(e.status().message(),
              HasSubstr("the validation split has no subjects"));

  r = Record(ds);
  r.test_subjects.push_back("ghost");
  e = ResolveEvalSplit(r, ds, EvalSplitRequest());
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(e.status().message(), HasSubstr("\"ghost\""));
}

TEST(EvalSplitTest, PartNames) {
  EXPECT_EQ(SplitPartName(SplitPart::kTest), "test");
  EXPECT_EQ(SplitPartName(SplitPart::kValidation), "validation");
  EXPECT_EQ(*ParseSplitPart("val"), SplitPart::kValidation);
  EXPECT_EQ(*ParseSplitPart("test"), SplitPart::kTest);
  EXPECT_FALSE(ParseSplitPart("train").ok());
}

}  // namespace
}  // namespace facetune::trainer
