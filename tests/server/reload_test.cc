// Hot reload under load: the real facetune-server binary on loopback with
// `--reload-seconds 1`, 8 callers (each its own connection) calling Transfer
// of the newest version in a loop, while the repository changes the four
// ways an operator changes it: a version published (renamed into place), a
// version removed, a corrupt version published, a version's bundle replaced
// in place. No call fails, and each caller's answers switch as documented
// (server/README.md, "Model repository"): to the new version once it loads,
// never to the corrupt one, to the replaced bundle's answers once it loads,
// and never back.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/model/bundle.h"
#include "facetune/v1/facetune.grpc.pb.h"
#include "gtest/gtest.h"
#include "tests/core/model/test_model.h"
#include "tests/server/load_test_util.h"
#include "tests/server/server_test_util.h"

namespace facetune::server {
namespace {

namespace fs = std::filesystem;
using ::facetune::server::testing::Callers;
using ::facetune::server::testing::RunningServer;
using ::facetune::server::testing::SmileTransferRequest;
using ::facetune::server::testing::StartServerBinary;
using ::facetune::server::testing::TempRepository;

constexpr int kCallers = 8;
constexpr std::chrono::seconds kCallDeadline(30);
// A rescan every second; a change is seen within a few.
constexpr std::chrono::seconds kChangeLimit(20);

// What one answer was: the version that served it and whether its face
// differs from the original bundle's.
struct Answer {
  int64_t version;
  bool replaced;
};

// Every caller's answers in order, and the latest answer of any caller.
class Answers {
 public:
  explicit Answers(std::string original_face)
      : original_(std::move(original_face)) {}

  void Add(int caller, const v1::TransferResponse& r) {
    std::lock_guard<std::mutex> lock(mu_);
    const Answer a{r.model().version(), r.meshes(0).draco() != original_};
    per_caller_[caller].push_back(a);
    latest_ = a;
  }
  Answer latest() {
    std::lock_guard<std::mutex> lock(mu_);
    return latest_;
  }
  std::vector<std::vector<Answer>> PerCaller() {
    std::lock_guard<std::mutex> lock(mu_);
    return per_caller_;
  }

 private:
  const std::string original_;
  std::mutex mu_;
  std::vector<std::vector<Answer>> per_caller_ =
      std::vector<std::vector<Answer>>(kCallers);
  Answer latest_{0, false};
};

// The test bundle with the "smile" style changed: the same template and
// network, other Transfer answers.
BundleContents ReplacementBundle() {
  BundleContents b = facetune::testing::IctTestModel().contents;
  for (size_t c = 0; c < b.expressions.size(); ++c) {
    if (b.expressions[c] != "smile") continue;
    for (float& v : b.class_styles[c]) v = 2 * v + 0.5f;
  }
  return b;
}

// Waits until `done()` holds; false after kChangeLimit.
bool WaitFor(const std::function<bool()>& done) {
  const auto until = std::chrono::steady_clock::now() + kChangeLimit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

v1::ListModelsResponse ListModels(v1::FaceTune::Stub& stub) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
  v1::ListModelsResponse r;
  const grpc::Status s = stub.ListModels(&ctx, v1::ListModelsRequest(), &r);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return r;
}

bool Lists(const v1::ListModelsResponse& r, int64_t version) {
  for (const v1::ModelInfo& m : r.models()) {
    if (m.model().version() == version) return true;
  }
  return false;
}

bool ListsFailure(const v1::ListModelsResponse& r, int64_t version) {
  for (const v1::ModelLoadFailure& f : r.failures()) {
    if (f.model().version() == version) return true;
  }
  return false;
}

// One caller's answers as text, e.g. "1 x40, 2 x12, 2 replaced x30".
std::string Describe(const std::vector<Answer>& answers) {
  std::string out;
  for (size_t i = 0; i < answers.size();) {
    size_t j = i;
    while (j < answers.size() && answers[j].version == answers[i].version &&
           answers[j].replaced == answers[i].replaced) {
      ++j;
    }
    absl::StrAppend(&out, out.empty() ? "" : ", ", answers[i].version,
                    answers[i].replaced ? " replaced" : "", " x", j - i);
    i = j;
  }
  return out;
}

// Renames `from` to `to`: one directory entry, atomic for readers.
void RenameOrDie(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  ASSERT_FALSE(ec) << from << " -> " << to << ": " << ec.message();
}

// The order of the states a caller may see: version 1, version 2, version 2
// replaced. -1: a state that must never be seen (the corrupt version 3).
int Stage(const Answer& a) {
  if (a.version == 1 && !a.replaced) return 0;
  if (a.version == 2) return a.replaced ? 2 : 1;
  return -1;
}

TEST(ServerReloadTest, PublishRemoveCorruptAndReplaceUnderLoadFailNoCall) {
  TempRepository dir;
  dir.AddModel("ict", 1);
  TempRepository staging;  // the same file system: renames are atomic
  absl::StatusOr<RunningServer> started = StartServerBinary(
      FACETUNE_SERVER_BINARY, dir.root(),
      {"--threads", "1", "--workers", "2", "--reload-seconds", "1"},
      staging.root() + "/server.log");
  ASSERT_TRUE(started.ok()) << started.status();
  RunningServer& server = *started;
  auto stub = v1::FaceTune::NewStub(server.probe);
  const v1::TransferRequest req = SmileTransferRequest();
  std::string original;
  {
    grpc::ClientContext ctx;
    v1::TransferResponse r;
    ASSERT_TRUE(stub->Transfer(&ctx, req, &r).ok());
    original = r.meshes(0).draco();
  }

  Answers answers(original);
  Callers callers(
      server.target, kCallers, [&](int caller, v1::FaceTune::Stub& s) {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + kCallDeadline);
        v1::TransferResponse r;
        grpc::Status status = s.Transfer(&ctx, req, &r);
        if (status.ok()) answers.Add(caller, r);
        return status;
      });
  const fs::path root(dir.root()), stage(staging.root());

  // 1. Publish version 2: written aside, renamed into place.
  staging.AddModel("ict", 2);
  ASSERT_NO_FATAL_FAILURE(RenameOrDie(stage / "ict" / "2", root / "ict" / "2"));
  EXPECT_TRUE(WaitFor([&] { return answers.latest().version == 2; }))
      << "version 2 never answered";
  // 2. Remove version 1 (moved out, then deleted).
  ASSERT_NO_FATAL_FAILURE(RenameOrDie(root / "ict" / "1", stage / "removed"));
  fs::remove_all(stage / "removed");
  EXPECT_TRUE(WaitFor([&] { return !Lists(ListModels(*stub), 1); }))
      << "version 1 still listed";
  // 3. Publish a corrupt version 3.
  staging.AddFile("ict/3/model.ftb", "not a bundle");
  ASSERT_NO_FATAL_FAILURE(RenameOrDie(stage / "ict" / "3", root / "ict" / "3"));
  EXPECT_TRUE(WaitFor([&] { return ListsFailure(ListModels(*stub), 3); }))
      << "the corrupt version 3 is not listed as a failure";
  // 4. Replace version 2's bundle in place (renamed over the file).
  const fs::path replacement = stage / "replacement.ftb";
  ASSERT_TRUE(WriteBundle(replacement.string(), ReplacementBundle()).ok());
  ASSERT_NO_FATAL_FAILURE(
      RenameOrDie(replacement, root / "ict" / "2" / "model.ftb"));
  EXPECT_TRUE(WaitFor([&] { return answers.latest().replaced; }))
      << "the replaced bundle never answered";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  callers.Stop();

  const int total = callers.codes().Total();
  EXPECT_EQ(callers.codes().Count(grpc::StatusCode::OK), total)
      << "failed calls:\n"
      << callers.codes().Describe();
  std::printf("%d call(s)\n%s", total, callers.codes().Describe().c_str());
  const std::vector<std::vector<Answer>> per_caller = answers.PerCaller();
  for (int c = 0; c < kCallers; ++c) {
    int stage_seen = 0;
    for (const Answer& a : per_caller[c]) {
      const int s = Stage(a);
      EXPECT_GE(s, stage_seen)
          << "caller " << c << " went back or saw the "
          << "corrupt version: " << Describe(per_caller[c]);
      if (s < stage_seen) break;
      stage_seen = s;
    }
    std::printf("caller %d: %s\n", c, Describe(per_caller[c]).c_str());
  }
  EXPECT_EQ(server.process->Stop(), 0) << server.process->ExitedError();
}

}  // namespace
}  // namespace facetune::server
