#include "server/worker_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <thread>

namespace facetune::server {
namespace {

thread_local bool initialized = false;

TEST(WorkerPoolTest, EveryWorkerRunsItsInitBeforeItsFirstTask) {
  std::atomic<int> inits{0};
  std::mutex mu;
  std::set<std::thread::id> ran_on;
  std::atomic<int> uninitialized{0};
  {
    WorkerPool pool(3, [&] {
      initialized = true;
      ++inits;
    });
    for (int i = 0; i < 64; ++i) {
      pool.Submit([&] {
        if (!initialized) ++uninitialized;
        std::lock_guard<std::mutex> lock(mu);
        ran_on.insert(std::this_thread::get_id());
      });
    }
  }  // joins after draining
  EXPECT_EQ(inits.load(), 3);
  EXPECT_EQ(uninitialized.load(), 0);
  EXPECT_FALSE(ran_on.empty());
  EXPECT_EQ(ran_on.count(std::this_thread::get_id()), 0u);
}

TEST(WorkerPoolTest, RunsEveryTaskWithoutAnInit) {
  std::atomic<int> done{0};
  {
    WorkerPool pool(2);
    for (int i = 0; i < 10; ++i) pool.Submit([&] { ++done; });
  }
  EXPECT_EQ(done.load(), 10);
}

}  // namespace
}  // namespace facetune::server
