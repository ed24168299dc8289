#include "server/cpu_affinity.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sched.h>

#include <thread>
#include <vector>

namespace facetune::server {
namespace {

using ::testing::ElementsAre;

TEST(ParsePinWorkersTest, AcceptsTheThreeModesOnly) {
  EXPECT_EQ(*ParsePinWorkers("auto"), PinWorkers::kAuto);
  EXPECT_EQ(*ParsePinWorkers("on"), PinWorkers::kOn);
  EXPECT_EQ(*ParsePinWorkers("off"), PinWorkers::kOff);
  const auto bad = ParsePinWorkers("yes");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("'yes'"), std::string::npos);
}

TEST(WorkerCpusTest, AutoPinsOnlyWhenTheWorkersFillTheMask) {
  const std::vector<int> mask = {2, 3, 6, 7};
  // 4 workers x 1 thread on 4 CPUs: one CPU each, in mask order.
  EXPECT_THAT(WorkerCpus(PinWorkers::kAuto, 0, 4, 1, mask), ElementsAre(2));
  EXPECT_THAT(WorkerCpus(PinWorkers::kAuto, 3, 4, 1, mask), ElementsAre(7));
  // 2 workers x 2 threads: a block of two CPUs each.
  EXPECT_THAT(WorkerCpus(PinWorkers::kAuto, 1, 2, 2, mask), ElementsAre(6, 7));
  // 2 workers x 1 thread on 4 CPUs (e.g. --workers from a CPU limit on a
  // shared node): the CPUs are not ours alone, so nothing is pinned.
  EXPECT_TRUE(WorkerCpus(PinWorkers::kAuto, 0, 2, 1, mask).empty());
  EXPECT_TRUE(WorkerCpus(PinWorkers::kAuto, 0, 8, 1, mask).empty());
}

TEST(WorkerCpusTest, OnWrapsAroundAndOffNeverPins) {
  const std::vector<int> mask = {0, 1};
  EXPECT_THAT(WorkerCpus(PinWorkers::kOn, 0, 3, 1, mask), ElementsAre(0));
  EXPECT_THAT(WorkerCpus(PinWorkers::kOn, 2, 3, 1, mask), ElementsAre(0));
  EXPECT_THAT(WorkerCpus(PinWorkers::kOn, 1, 1, 4, mask), ElementsAre(0, 1));
  EXPECT_TRUE(WorkerCpus(PinWorkers::kOff, 0, 2, 1, mask).empty());
  EXPECT_TRUE(WorkerCpus(PinWorkers::kOn, 0, 2, 1, {}).empty());
  EXPECT_TRUE(WorkerCpus(PinWorkers::kOn, 0, 0, 1, mask).empty());
}

TEST(PinCurrentThreadTest, RestrictsOnlyTheCallingThread) {
  const std::vector<int> before = AffinityCpus();
  ASSERT_FALSE(before.empty());
  const int last = before.back();
  std::vector<int> in_thread;
  absl::Status status;
  std::thread t([&] {
    status = PinCurrentThread({last});
    in_thread = AffinityCpus();
    // The pinned thread runs on that CPU from now on.
    if (status.ok()) {
      EXPECT_EQ(sched_getcpu(), last);
    }
  });
  t.join();
  ASSERT_TRUE(status.ok()) << status;
  EXPECT_THAT(in_thread, ElementsAre(last));
  EXPECT_EQ(AffinityCpus(), before);  // this thread is untouched
}

TEST(PinCurrentThreadTest, RejectsNoCpusAndCpusOutOfRange) {
  EXPECT_EQ(PinCurrentThread({}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(PinCurrentThread({-1}).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(PinCurrentThread({CPU_SETSIZE}).code(),
            absl::StatusCode::kInvalidArgument);
  // A CPU this machine does not have: the kernel refuses, and the message
  // names it.
  std::thread t([] {
    const absl::Status s = PinCurrentThread({CPU_SETSIZE - 1});
    EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(s.message().find(std::to_string(CPU_SETSIZE - 1)),
              std::string::npos);
  });
  t.join();
}

}  // namespace
}  // namespace facetune::server
