#include "server/model_repository.h"

#include <chrono>
#include <filesystem>
#include <thread>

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
