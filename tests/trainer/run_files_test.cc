#include "trainer/run_files.h"

#include <filesystem>
#include <fstream>
#include <string>

#include "core/util/file.h"
#include "gtest/gtest.h"

namespace facetune::trainer {
namespace {
namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void Write(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string Read(const std::string& path) {
  absl::StatusOr<std::string> s = ReadFileToString(path);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : "";
}

TEST(RunFilesTest, RecognisesCoreTemporaryNames) {
  for (const char* p : {"/d/checkpoint.pt", "/d/model.ftb", "/d/train.csv",
                        "/d/report.md", "/d/noext"}) {
    const std::string name = fs::path(TemporarySiblingPath(p)).filename();
    EXPECT_TRUE(IsTemporaryName(name)) << name;
  }
  for (const char* name :
       {"checkpoint.pt", "model.ftb", ".train.lock", ".model.tmp-.ftb",
        ".model.tmp-12.ftb", ".model.tmp-12-x.ftb", "model.tmp-1-2.ftb",
        ".model.tmp-1-2.ftb.old", ".tmp-1-2"}) {
    EXPECT_FALSE(IsTemporaryName(name)) << name;
  }
}

TEST(RunFilesTest, RemovesOnlyTemporaries) {
  const std::string dir = FreshDir("stale");
  Write(dir + "/model.ftb", "keep");
  Write(dir + "/.model.tmp-123-0.ftb", "half");
  Write(dir + "/.checkpoint.tmp-9-4.pt", "half");
  fs::create_directories(dir + "/.sub.tmp-1-1");  // not a regular file
  absl::StatusOr<std::vector<std::string>> removed =
      RemoveStaleTemporaries(dir);
  ASSERT_TRUE(removed.ok()) << removed.status();
  EXPECT_EQ(removed->size(), 2u);
  EXPECT_TRUE(fs::exists(dir + "/model.ftb"));
  EXPECT_TRUE(fs::exists(dir + "/.sub.tmp-1-1"));
  EXPECT_FALSE(fs::exists(dir + "/.model.tmp-123-0.ftb"));
  EXPECT_FALSE(fs::exists(dir + "/.checkpoint.tmp-9-4.pt"));
  removed = RemoveStaleTemporaries(dir + "/missing");
  ASSERT_TRUE(removed.ok());
  EXPECT_TRUE(removed->empty());
}

TEST(RunFilesTest, WriteDurablyReplacesWholeAndLeavesNoTemporary) {
  const std::string dir = FreshDir("durable");
  ASSERT_TRUE(WriteDurably(dir + "/a.bin", "first", "unused-point").ok());
  ASSERT_TRUE(WriteDurably(dir + "/a.bin", "second, longer", "").ok());
  EXPECT_EQ(Read(dir + "/a.bin"), "second, longer");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  EXPECT_FALSE(WriteDurably(dir + "/no/such/dir/a.bin", "x", "").ok());
}

TEST(RunFilesTest, CheckpointFrameDetectsTruncationAndDamage) {
  const std::string archive(1000, 'a');
  const std::string framed = FrameCheckpoint(archive);
  absl::StatusOr<absl::string_view> body = UnframeCheckpoint(framed);
  ASSERT_TRUE(body.ok()) << body.status();
  EXPECT_EQ(*body, archive);
  for (size_t cut :
       {size_t{0}, size_t{10}, framed.size() / 2, framed.size() - 1}) {
    body = UnframeCheckpoint(framed.substr(0, cut));
    EXPECT_EQ(body.status().code(), absl::StatusCode::kDataLoss) << cut;
    EXPECT_NE(body.status().message().find("truncated"),
              absl::string_view::npos)
        << body.status();
  }
  std::string damaged = framed;
  damaged[500] = 'b';
  body = UnframeCheckpoint(damaged);
  EXPECT_EQ(body.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(body.status().message().find("checksum mismatch"),
            absl::string_view::npos);
  // The marker kept, the body cut: the length does not match.
  body = UnframeCheckpoint(framed.substr(100));
  EXPECT_EQ(body.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(body.status().message().find("length mismatch"),
            absl::string_view::npos);
}

TEST(RunFilesTest, CheckCheckpointFileNamesThePath) {
  const std::string path = FreshDir("check") + "/checkpoint.pt";
  EXPECT_TRUE(CheckCheckpointFile(path).ok());  // absent: a fresh start
  const std::string framed = FrameCheckpoint("archive bytes");
  Write(path, framed);
  EXPECT_TRUE(CheckCheckpointFile(path).ok());
  Write(path, framed.substr(0, 20));
  const absl::Status s = CheckCheckpointFile(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(s.message().find("cannot load checkpoint " + path + ": "),
            absl::string_view::npos)
      << s;
}

TEST(RunFilesTest, TruncateTrainLogKeepsEachStepOnceUpToTheCheckpoint) {
  const std::string path = FreshDir("log") + "/train.csv";
  // A resumed run that had already been killed once after its checkpoint
  // at step 10 (row 15 written twice), then again mid-row.
  Write(path, "step,loss\n5,1.0\n10,0.9\n15,0.8\n15,0.8\n20,0.7\n2");
  absl::StatusOr<int> dropped = TruncateTrainLog(path, 15);
  ASSERT_TRUE(dropped.ok()) << dropped.status();
  EXPECT_EQ(*dropped, 3);
  EXPECT_EQ(Read(path), "step,loss\n5,1.0\n10,0.9\n15,0.8\n");
  dropped = TruncateTrainLog(path, 15);  // nothing more to drop
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 0);
  dropped = TruncateTrainLog(path, 5);
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 2);
  EXPECT_EQ(Read(path), "step,loss\n5,1.0\n");
  dropped = TruncateTrainLog(path + ".missing", 5);
  ASSERT_TRUE(dropped.ok());
  EXPECT_EQ(*dropped, 0);
}

TEST(RunFilesTest, TrainLogAppendsAndHeadsAnEmptyFile) {
  const std::string path = FreshDir("trainlog") + "/train.csv";
  {
    TrainLog log;
    ASSERT_TRUE(log.Open(path, /*fresh=*/true, "h\n").ok());
    ASSERT_TRUE(log.Append("1\n").ok());
    ASSERT_TRUE(log.Sync().ok());
  }
  {
    TrainLog log;
    ASSERT_TRUE(log.Open(path, /*fresh=*/false, "h\n").ok());
    ASSERT_TRUE(log.Append("2\n").ok());
  }
  EXPECT_EQ(Read(path), "h\n1\n2\n");
  {
    TrainLog log;
    ASSERT_TRUE(log.Open(path, /*fresh=*/true, "h\n").ok());
  }
  EXPECT_EQ(Read(path), "h\n");
}

TEST(RunFilesTest, CrashPointIsInertWithoutTheVariable) {
  // The suite runs without FACETUNE_TRAIN_CRASH_AT; reaching a point must
  // not kill the process.
  CrashPoint("step");
  CrashPoint("checkpoint");
  SUCCEED();
}

}  // namespace
}  // namespace facetune::trainer
