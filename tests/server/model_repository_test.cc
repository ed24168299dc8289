#include "server/model_repository.h"

#include <fcntl.h>
#include <sys/stat.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

using ::facetune::server::testing::TempRepository;

std::unique_ptr<ModelRepository> MustCreate(const std::string& root) {
  ModelRepositoryOptions o;
  o.root = root;
  auto r = ModelRepository::Create(o);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *std::move(r) : nullptr;
}

TEST(ModelRepositoryTest, RejectsAMissingOrEmptyRoot) {
  ModelRepositoryOptions o;
  EXPECT_EQ(ModelRepository::Create(o).status().code(),
            absl::StatusCode::kInvalidArgument);
  o.root = "/nonexistent/facetune/models";
  auto r = ModelRepository::Create(o);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("/nonexistent/facetune/models"),
            std::string::npos);
}

TEST(ModelRepositoryTest, EmptyRepositoryLoadsNothing) {
  TempRepository dir;
  auto repo = MustCreate(dir.root());
  ASSERT_NE(repo, nullptr);
  EXPECT_EQ(repo->size(), 0);
  auto m = repo->Get("ict", 0);
  EXPECT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(m.status().message().find("unknown model 'ict'; loaded: none"),
            std::string::npos)
      << m.status();
}

TEST(ModelRepositoryTest, LoadsEveryVersionAndSkipsBrokenOnes) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  dir.AddModel("ict", 7);
  dir.AddModel("other", 2);
  dir.AddFile("ict/9/model.ftb", "not a bundle");  // broken: skipped
  dir.AddFile("ict/v3/model.ftb", "ignored");      // not a version
  dir.AddFile("ict/05/model.ftb", "ignored");      // leading zero
  dir.AddFile("ict/4/README", "no bundle here");   // no model.ftb
  dir.AddFile("stray-file", "x");
  auto repo = MustCreate(dir.root());
  ASSERT_NE(repo, nullptr);
  EXPECT_EQ(repo->size(), 3);

  auto newest = repo->Get("ict");
  ASSERT_TRUE(newest.ok()) << newest.status();
  EXPECT_EQ((*newest)->version, 7);
  EXPECT_EQ((*newest)->name, "ict");
  // The directory names win over the bundle's own ("test-ict" v3).
  EXPECT_EQ((*newest)->model->name(), "ict");
  EXPECT_EQ((*newest)->model->version(), 7);
  EXPECT_GT((*newest)->load_seconds, 0.0);
  EXPECT_EQ((*newest)->model->template_mesh().num_vertices(), 6706);

  auto v1 = repo->Get("ict", 1);
  ASSERT_TRUE(v1.ok());
  EXPECT_EQ((*v1)->version, 1);

  auto missing = repo->Get("ict", 9);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find(
                "model 'ict' has no version 9; loaded versions: 1, 7"),
            std::string::npos)
      << missing.status();
  auto unknown = repo->Get("nope");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("loaded: ict, other"),
            std::string::npos)
      << unknown.status();
  EXPECT_EQ(repo->Get("").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(repo->Get("ict", -1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ModelRepositoryTest, ReloadAddsChangesAndRemovesKeepingOldHandles) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  auto repo = MustCreate(dir.root());
  ASSERT_NE(repo, nullptr);
  int swaps = 0;
  size_t last_names = 0;
  repo->SetOnSwap([&](const ModelRepository::Snapshot& s) {
    ++swaps;
    last_names = s.size();
  });
  auto held = repo->Get("ict");
  ASSERT_TRUE(held.ok());
  EXPECT_EQ((*held)->version, 1);

  dir.AddModel("ict", 2);
  auto report = repo->Reload();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->loaded, 1);
  EXPECT_EQ(report->unchanged, 1);
  EXPECT_EQ(swaps, 1);
  EXPECT_EQ(last_names, 1u);
  auto newest = repo->Get("ict");
  ASSERT_TRUE(newest.ok());
  EXPECT_EQ((*newest)->version, 2);
  // Unchanged versions keep their object.
  auto v1 = repo->Get("ict", 1);
  ASSERT_TRUE(v1.ok());
  EXPECT_EQ(v1->get(), held->get());

  // Remove version 1: the held handle still works.
  std::filesystem::remove_all(std::filesystem::path(dir.root()) / "ict" / "1");
  report = repo->Reload();
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->removed, 1);
  EXPECT_EQ(repo->Get("ict", 1).status().code(), absl::StatusCode::kNotFound);
  auto codes =
      (*held)->model->Encode({{(*held)->model->template_mesh().positions}});
  EXPECT_TRUE(codes.ok()) << codes.status();

  // A changed file that is now broken keeps the loaded version.
  dir.AddFile("ict/2/model.ftb", "truncated");
  report = repo->Reload();
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->failed, 1);
  auto still = repo->Get("ict");
  ASSERT_TRUE(still.ok());
  EXPECT_EQ((*still)->version, 2);
}

// The file's nanosecond mtime, set to `ns`.
void SetMtime(const std::string& path, int64_t ns) {
  timespec times[2];
  times[0].tv_sec = times[1].tv_sec = ns / 1000000000;
  times[0].tv_nsec = times[1].tv_nsec = ns % 1000000000;
  ASSERT_EQ(utimensat(AT_FDCWD, path.c_str(), times, 0), 0) << path;
}

TEST(ModelRepositoryTest, AFailedBundleIsTriedAgainOnlyWhenItsFileChanges) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  const std::string bad = dir.AddFile("ict/2/model.ftb", "not a bundle");
  dir.AddFile("ict/3/README", "no bundle here");
  auto repo = MustCreate(dir.root());
  ASSERT_NE(repo, nullptr);
  std::vector<std::string> reported;
  repo->SetOnLoadFailure([&](const ModelLoadFailure& f) {
    reported.push_back(absl::StrCat(f.name, " v", f.version));
  });
  auto failures = repo->failures();
  ASSERT_EQ(failures->size(), 2u);
  EXPECT_EQ((*failures)[0].version, 2);
  EXPECT_FALSE((*failures)[0].status.ok());
  EXPECT_FALSE((*failures)[0].serving_previous);
  EXPECT_EQ((*failures)[1].version, 3);
  EXPECT_EQ((*failures)[1].status.code(), absl::StatusCode::kNotFound);
  auto missing = repo->Get("ict", 2);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(
      missing.status().message().find("version 2 is not served as on disk: "),
      std::string::npos)
      << missing.status();

  // Unchanged files: not tried, logged or reported again.
  for (int i = 0; i < 3; ++i) {
    auto r = repo->Reload();
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->failed, 0);
    EXPECT_EQ(r->still_failing, 2);
    EXPECT_EQ(r->loaded, 0);
  }
  EXPECT_TRUE(reported.empty());
  EXPECT_EQ(repo->failures()->size(), 2u);

  // Another broken file renamed into place with the same size and mtime
  // (what `cp -p` and a rename give): a new inode, tried and reported.
  struct stat st;
  ASSERT_EQ(stat(bad.c_str(), &st), 0);
  const int64_t mtime =
      int64_t{st.st_mtim.tv_sec} * 1000000000 + st.st_mtim.tv_nsec;
  const std::string other = dir.AddFile("ict/2/next.tmp", "not a bundlE");
  SetMtime(other, mtime);
  std::filesystem::rename(other, bad);
  auto r = repo->Reload();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->failed, 1);
  EXPECT_EQ(r->still_failing, 1);
  EXPECT_EQ(reported, (std::vector<std::string>{"ict v2"}));

  // A valid bundle: loaded, and no longer a failure.
  std::filesystem::remove(bad);
  dir.AddModel("ict", 2);
  r = repo->Reload();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->loaded, 1);
  EXPECT_TRUE(repo->Get("ict", 2).ok());
  failures = repo->failures();
  ASSERT_EQ(failures->size(), 1u);
  EXPECT_EQ((*failures)[0].version, 3);

  // Broken again over a loaded version: the loaded one is kept and listed as
  // served.
  dir.AddFile("ict/2/model.ftb", "truncated");
  r = repo->Reload();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->failed, 1);
  EXPECT_TRUE(repo->Get("ict", 2).ok());
  failures = repo->failures();
  ASSERT_EQ(failures->size(), 2u);
  EXPECT_EQ((*failures)[0].version, 2);
  EXPECT_TRUE((*failures)[0].serving_previous);
  r = repo->Reload();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->failed, 0);
  EXPECT_EQ(reported.size(), 2u);
}

TEST(ModelRepositoryTest, PollThreadPicksUpNewVersions) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  ModelRepositoryOptions o;
  o.root = dir.root();
  o.poll_interval = std::chrono::milliseconds(20);
  auto repo = ModelRepository::Create(o);
  ASSERT_TRUE(repo.ok());
  dir.AddModel("ict", 3);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while ((*repo)->size() < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  auto newest = (*repo)->Get("ict");
  ASSERT_TRUE(newest.ok());
  EXPECT_EQ((*newest)->version, 3);
  (*repo)->Stop();
  (*repo)->Stop();  // idempotent
}

}  // namespace
}  // namespace facetune::server
