#include "core/data/dataset.h"

#include <algorithm>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/mesh/mesh_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"

namespace facetune {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

Mesh Tetra() {
  Mesh m;
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.triangles.resize(4, 3);
  m.triangles << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  return m;
}

std::string NewDir(const std::string& name) {
  const std::string d = testing::TempDir() + "/" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Subject s, expression k: the tetrahedron shifted by (s, k, 0).
void WriteFaceScape(const std::string& root, int subjects,
                    const std::set<std::pair<int, int>>& missing = {}) {
  for (int s = 0; s < subjects; ++s) {
    const std::string dir = absl::StrFormat("%s/s%02d/models_reg", root, s);
    fs::create_directories(dir);
    for (int k = 0; k < 20; ++k) {
      if (missing.count({s, k})) continue;
      Mesh m = Tetra();
      m.positions.col(0).array() += s;
      m.positions.col(1).array() += k;
      ASSERT_TRUE(
          WriteMesh(absl::StrCat(dir, "/", k + 1, "_",
                                 std::string(kFaceScapeExpressions[k]), ".obj"),
                    m)
              .ok());
    }
  }
}

TEST(FaceScapeTest, LoadsEveryFileInOrder) {
  const std::string root = NewDir("fs-ok");
  WriteFaceScape(root, 3);
  FaceScapeOptions opt;
  std::vector<std::string> warnings;
  opt.warn = [&](const std::string& w) { warnings.push_back(w); };
  auto ds = LoadFaceScape(root, opt);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_TRUE(warnings.empty());
  ASSERT_EQ(ds->subjects, (std::vector<std::string>{"s00", "s01", "s02"}));
  ASSERT_EQ(ds->expressions.size(), 20u);
  EXPECT_EQ(ds->expressions[16], "cheek_blowing");
  ASSERT_EQ(ds->samples.size(), 60u);
  const FaceSample& x = ds->samples[ds->Find(2, 7)];
  EXPECT_EQ(x.positions(0, 0), 2.0f);
  EXPECT_EQ(x.positions(0, 1), 7.0f);
  EXPECT_EQ(ds->topology.num_faces(), 4);
}

TEST(FaceScapeTest, MissingFilesAreSkippedWithAWarning) {
  const std::string root = NewDir("fs-missing");
  WriteFaceScape(root, 2, {{0, 5}, {1, 0}});  // s01 has no neutral
  FaceScapeOptions opt;
  std::vector<std::string> warnings;
  opt.warn = [&](const std::string& w) { warnings.push_back(w); };
  auto ds = LoadFaceScape(root, opt);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_EQ(ds->subjects, (std::vector<std::string>{"s00"}));
  EXPECT_EQ(ds->samples.size(), 19u);
  EXPECT_EQ(ds->Find(0, 5), -1);
  ASSERT_EQ(warnings.size(), 3u);
  EXPECT_THAT(warnings[0], HasSubstr("6_jaw_right.obj"));
  EXPECT_THAT(warnings[2], HasSubstr("s01 has no neutral"));
}

TEST(FaceScapeTest, RejectsAnotherTopologyNamingTheFile) {
  const std::string root = NewDir("fs-topo");
  WriteFaceScape(root, 2);
  Mesh other = Tetra();
  std::swap(other.triangles(1, 1), other.triangles(1, 2));
  ASSERT_TRUE(
      WriteMesh(root + "/s01/models_reg/3_mouth_stretch.obj", other).ok());
  auto ds = LoadFaceScape(root);
  EXPECT_EQ(ds.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(ds.status().message()),
              HasSubstr("3_mouth_stretch.obj"));
  EXPECT_THAT(std::string(ds.status().message()), HasSubstr("wrong topology"));
}

TEST(FaceScapeTest, EmptyOrMissingRoot) {
  EXPECT_EQ(LoadFaceScape(testing::TempDir() + "/nope").status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(LoadFaceScape(NewDir("fs-empty")).status().code(),
            absl::StatusCode::kNotFound);
}

// Writes subject `subject`'s file <k>_<name>.obj for each name (k from 1).
void WriteClasses(const std::string& root, const std::string& subject,
                  const std::vector<std::string>& names) {
  const std::string dir = root + "/" + subject + "/models_reg";
  fs::create_directories(dir);
  for (size_t k = 0; k < names.size(); ++k) {
    ASSERT_TRUE(
        WriteMesh(absl::StrCat(dir, "/", k + 1, "_", names[k], ".obj"), Tetra())
            .ok());
  }
}

TEST(FaceScapeTest, ClassesComeFromTheFileNames) {
  const std::string root = NewDir("fs-classes");
  WriteClasses(root, "a", {"neutral", "eyeBlink_L", "jaw_open_wide"});
  WriteClasses(root, "b", {"neutral", "eyeBlink_L"});  // class 3 missing
  FaceScapeOptions opt;
  opt.warn = [](const std::string&) {};
  auto ds = LoadFaceScape(root, opt);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_EQ(ds->expressions, (std::vector<std::string>{"neutral", "eyeBlink_L",
                                                       "jaw_open_wide"}));
  EXPECT_EQ(ds->samples.size(), 5u);
  EXPECT_EQ(ds->Find(1, 2), -1);
}

TEST(FaceScapeTest, RejectsAnInconsistentClassList) {
  std::string root = NewDir("fs-conflict");
  WriteClasses(root, "a", {"neutral", "smile"});
  WriteClasses(root, "b", {"neutral", "grin"});
  auto names = ListFaceScapeClasses(root);
  EXPECT_EQ(names.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(names.status().message()),
              HasSubstr("class 2 is \"smile\" in other subjects"));

  root = NewDir("fs-gap");
  WriteClasses(root, "a", {"neutral"});
  ASSERT_TRUE(WriteMesh(root + "/a/models_reg/3_smile.obj", Tetra()).ok());
  names = ListFaceScapeClasses(root);
  EXPECT_EQ(names.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(names.status().message()),
              HasSubstr("no subject has class 2"));

  root = NewDir("fs-first");
  WriteClasses(root, "a", {"smile", "neutral"});
  names = ListFaceScapeClasses(root);
  EXPECT_EQ(names.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(names.status().message()),
              HasSubstr("class 1 is \"smile\""));
}

TEST(ClassSupportTest, WeightsAreTheTrainingMotionOverTheThreshold) {
  // Two vertices, classes neutral / a / b; subject 0 moves vertex 1 by 0.04
  // mm in class a, subject 1 by 0.16 mm (mean 0.1: weight 1); class b moves
  // vertex 0 by 0.02 mm in subject 0 only (b is missing in subject 1).
  Dataset ds;
  ds.topology.positions = Positions::Zero(2, 3);
  ds.subjects = {"s0", "s1"};
  ds.expressions = {"neutral", "a", "b"};
  const auto add = [&](int s, int k, int v, float mm) {
    FaceSample x;
    x.subject = s;
    x.expression = k;
    x.positions = Positions::Zero(2, 3);
    if (v >= 0) x.positions(v, 2) = mm;
    ds.samples.push_back(x);
  };
  add(0, 0, -1, 0);
  add(0, 1, 1, 0.04f);
  add(0, 2, 0, 0.02f);
  add(1, 0, -1, 0);
  add(1, 1, 1, 0.16f);
  const std::vector<uint8_t> w = ClassSupportWeights(ds, {0, 1});
  ASSERT_EQ(w.size(), 6u);
  EXPECT_EQ(w[0], 255);  // neutral keeps everything
  EXPECT_EQ(w[1], 255);
  EXPECT_EQ(w[2], 0);    // a never moves vertex 0
  EXPECT_EQ(w[3], 255);  // a moves vertex 1 by 0.1 mm on average
  EXPECT_EQ(w[4], 51);   // b: 0.02 / 0.1 of 255
  EXPECT_EQ(w[5], 0);
  // Only subject 0: a moves vertex 1 by 0.04 mm, 0.4 of the threshold.
  EXPECT_EQ(ClassSupportWeights(ds, {0})[3], 102);
  // No neutral among the subjects: none.
  Dataset no_neutral = ds;
  no_neutral.samples.erase(no_neutral.samples.begin());
  no_neutral.samples.erase(no_neutral.samples.begin() + 2);
  EXPECT_TRUE(ClassSupportWeights(no_neutral, {0, 1}).empty());
}

TEST(ComaTest, PaperFrameSelection) {
  const std::string root = NewDir("coma");
  // Two subjects, sequences "bareteeth" (apex at frame 30) and "eyebrow"
  // (apex at frame 5: the window is clipped at frame 1).
  for (const std::string subject : {"FaceTalk_a", "FaceTalk_b"}) {
    for (const auto& [seq, apex] : std::vector<std::pair<std::string, int>>{
             {"bareteeth", 30}, {"eyebrow", 5}}) {
      const std::string dir = root + "/" + subject + "/" + seq;
      fs::create_directories(dir);
      for (int f = 0; f < 45; ++f) {
        Mesh m = Tetra();
        m.positions(3, 2) +=
            1.0f - std::abs(f - apex) / 50.0f - (f == 0 ? 0.4f : 0.0f);
        ASSERT_TRUE(
            WriteMesh(absl::StrFormat("%s/%s.%06d.ply", dir, seq, f), m).ok());
      }
    }
  }
  auto ds = LoadComa(root);
  ASSERT_TRUE(ds.ok()) << ds.status();
  EXPECT_EQ(ds->expressions,
            (std::vector<std::string>{"neutral", "bareteeth", "eyebrow"}));
  ASSERT_EQ(ds->subjects.size(), 2u);
  std::vector<int> frames_bare, frames_brow, neutral;
  for (const FaceSample& s : ds->samples) {
    if (s.subject != 0) continue;
    if (s.expression == 1) frames_bare.push_back(s.frame);
    if (s.expression == 2) frames_brow.push_back(s.frame);
    if (s.expression == 0) neutral.push_back(s.frame);
  }
  EXPECT_EQ(neutral, (std::vector<int>{0, 0}));  // first frame of each sequence
  ASSERT_EQ(frames_bare.size(), 21u);
  EXPECT_EQ(frames_bare.front(), 20);
  EXPECT_EQ(frames_bare.back(), 40);
  ASSERT_EQ(frames_brow.size(), 15u);  // frames 1..15
  EXPECT_EQ(frames_brow.front(), 1);
}

TEST(SplitTest, DisjointDeterministicAndSized) {
  Dataset ds;
  for (int i = 0; i < 50; ++i) ds.subjects.push_back(absl::StrCat("s", i));
  const Split a = SplitBySubject(ds, 0.2, 3);
  const Split b = SplitBySubject(ds, 0.2, 3);
  EXPECT_EQ(a.test_subjects, b.test_subjects);
  EXPECT_EQ(a.test_subjects.size(), 10u);
  EXPECT_EQ(a.train_subjects.size(), 40u);
  std::set<int> all(a.test_subjects.begin(), a.test_subjects.end());
  for (int s : a.train_subjects) EXPECT_TRUE(all.insert(s).second) << s;
  EXPECT_EQ(all.size(), 50u);
  EXPECT_NE(SplitBySubject(ds, 0.2, 4).test_subjects, a.test_subjects);
  ds.subjects.resize(2);
  EXPECT_EQ(SplitBySubject(ds, 0.01, 1).test_subjects.size(), 1u);
}

TEST(SplitTest, ThreeWayKeepsTheTestPartAndIsDisjoint) {
  Dataset ds;
  for (int i = 0; i < 50; ++i) ds.subjects.push_back(absl::StrCat("s", i));
  for (const uint64_t seed : {3u, 7u, 11u}) {
    const Split two = SplitBySubject(ds, 0.2, seed);
    const Split a = SplitBySubject(ds, 0.2, 0.1, seed);
    const Split b = SplitBySubject(ds, 0.2, 0.1, seed);
    // The test subjects are the two-way split's, whatever val_fraction.
    EXPECT_EQ(a.test_subjects, two.test_subjects) << seed;
    EXPECT_EQ(SplitBySubject(ds, 0.2, 0.3, seed).test_subjects,
              two.test_subjects);
    EXPECT_TRUE(two.val_subjects.empty());
    // Deterministic.
    EXPECT_EQ(a.train_subjects, b.train_subjects);
    EXPECT_EQ(a.val_subjects, b.val_subjects);
    EXPECT_EQ(a.test_subjects, b.test_subjects);
    EXPECT_EQ(a.test_subjects.size(), 10u);
    EXPECT_EQ(a.val_subjects.size(), 5u);
    EXPECT_EQ(a.train_subjects.size(), 35u);
    // Disjoint, covering, sorted; validation comes out of the old training
    // part.
    std::set<int> all;
    for (const auto* part :
         {&a.train_subjects, &a.val_subjects, &a.test_subjects}) {
      EXPECT_TRUE(std::is_sorted(part->begin(), part->end()));
      for (int s : *part) EXPECT_TRUE(all.insert(s).second) << s;
    }
    EXPECT_EQ(all.size(), 50u);
    const std::set<int> old_train(two.train_subjects.begin(),
                                  two.train_subjects.end());
    for (int s : a.val_subjects) EXPECT_EQ(old_train.count(s), 1u) << s;
  }
  EXPECT_NE(SplitBySubject(ds, 0.2, 0.1, 4).val_subjects,
            SplitBySubject(ds, 0.2, 0.1, 3).val_subjects);
}

TEST(SplitTest, ValidationHasTwoSubjectsAndLeavesOneToTrain) {
  Dataset ds;
  for (int i = 0; i < 12; ++i) ds.subjects.push_back(absl::StrCat("s", i));
  Split s = SplitBySubject(ds, 0.25, 0.1, 7);  // round(1.2) = 1 -> 2
  EXPECT_EQ(s.test_subjects.size(), 3u);
  EXPECT_EQ(s.val_subjects.size(), 2u);
  EXPECT_EQ(s.train_subjects.size(), 7u);
  EXPECT_TRUE(SplitBySubject(ds, 0.25, 0.0, 7).val_subjects.empty());
  s = SplitBySubject(ds, 0.5, 0.9, 7);  // 6 test, at most 5 validation
  EXPECT_EQ(s.test_subjects.size(), 6u);
  EXPECT_EQ(s.val_subjects.size(), 5u);
  EXPECT_EQ(s.train_subjects.size(), 1u);
  ds.subjects.resize(2);
  s = SplitBySubject(ds, 0.5, 0.5, 7);
  EXPECT_EQ(s.test_subjects.size(), 1u);
  EXPECT_TRUE(s.val_subjects.empty());
  EXPECT_EQ(s.train_subjects.size(), 1u);
}

// Two subjects of the tetrahedron, neutral and one class.
Dataset TinyDataset() {
  Dataset ds;
  ds.topology = Tetra();
  ds.subjects = {"a", "b"};
  ds.expressions = {"neutral", "smile"};
  for (int s = 0; s < 2; ++s) {
    for (int e = 0; e < 2; ++e) {
      FaceSample x;
      x.subject = s;
      x.expression = e;
      x.positions = Tetra().positions;
      x.positions.array() += static_cast<float>(s + 0.5 * e);
      ds.samples.push_back(x);
    }
  }
  return ds;
}

TEST(FingerprintTest, StableAndChangesWithAnyContent) {
  const Dataset ds = TinyDataset();
  const std::string fp = DatasetFingerprint(ds);
  EXPECT_EQ(fp.size(), 16u);
  EXPECT_EQ(fp.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(DatasetFingerprint(TinyDataset()), fp);
  // Fixed: the same data gives these digits on every run and machine (and
  // build: a bundle stores them to recognise its training data).
  EXPECT_EQ(fp, "1a02264a1d6852a9");
  Dataset d = ds;
  d.samples[3].positions(2, 1) += 1e-6f;  // one coordinate, one ulp or so
  EXPECT_NE(DatasetFingerprint(d), fp);
  d = ds;
  d.subjects[1] = "c";
  EXPECT_NE(DatasetFingerprint(d), fp);
  d = ds;
  d.expressions[1] = "grin";
  EXPECT_NE(DatasetFingerprint(d), fp);
  d = ds;
  d.samples.pop_back();
  EXPECT_NE(DatasetFingerprint(d), fp);
  d = ds;
  d.samples[0].frame = 3;
  EXPECT_NE(DatasetFingerprint(d), fp);
}

TEST(FingerprintTest, SameFilesGiveTheSameFingerprint) {
  const std::string a = NewDir("fingerprint_a");
  const std::string b = NewDir("fingerprint_b");
  WriteFaceScape(a, 3);
  WriteFaceScape(b, 3);
  auto da = LoadFaceScape(a);
  auto db = LoadFaceScape(b);
  ASSERT_TRUE(da.ok()) << da.status();
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_EQ(DatasetFingerprint(*da), DatasetFingerprint(*db));
  WriteFaceScape(b, 4);  // one more subject
  db = LoadFaceScape(b);
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_NE(DatasetFingerprint(*da), DatasetFingerprint(*db));
}

TEST(StatsTest, MeanAndStdOverTrainingSubjects) {
  Dataset ds;
  ds.topology = Tetra();
  ds.subjects = {"a", "b", "c"};
  for (int s = 0; s < 3; ++s) {
    FaceSample x;
    x.subject = s;
    x.positions = Tetra().positions;
    x.positions.array() += static_cast<float>(2 * s);  // 0, 2, 4
    ds.samples.push_back(x);
  }
  auto st = ComputeVertexStats(ds, {0, 1});
  ASSERT_TRUE(st.ok());
  EXPECT_FLOAT_EQ(st->mean(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(st->std(0, 0), 1.0f);
  EXPECT_FALSE(ComputeVertexStats(ds, {}).ok());
}

}  // namespace
}  // namespace facetune
