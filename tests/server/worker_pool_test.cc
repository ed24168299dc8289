#include "server/worker_pool.h"

#include <gtest/gtest.h>
#include <pthread.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace facetune::server {
namespace {

thread_local bool initialized = false;

TEST(WorkerPoolTest, EveryWorkerRunsItsInitBeforeItsFirstTask) {
  std::atomic<int> inits{0};
  std::mutex mu;
  std::set<std::thread::id> ran_on;
  std::set<int> indices;
  std::set<std::string> names;
  std::atomic<int> uninitialized{0};
  {
    WorkerPool pool(3, [&](int worker) {
      initialized = true;
      ++inits;
      char name[16] = {};
      pthread_getname_np(pthread_self(), name, sizeof(name));
      std::lock_guard<std::mutex> lock(mu);
      indices.insert(worker);
      names.insert(name);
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
  EXPECT_EQ(indices, (std::set<int>{0, 1, 2}));  // each index once
  EXPECT_EQ(names, (std::set<std::string>{"ft-worker-0", "ft-worker-1",
                                          "ft-worker-2"}));
  EXPECT_EQ(uninitialized.load(), 0);
  EXPECT_FALSE(ran_on.empty());
  EXPECT_EQ(ran_on.count(std::this_thread::get_id()), 0u);
}

TEST(WorkerPoolTest, SequentialTasksStayOnOneWorker) {
  // Each task submitted once the previous one finished and its worker is
  // idle again: the worker that became idle last takes it, so all run on
  // one thread.
  WorkerPool pool(3);
  std::set<std::thread::id> ran_on;
  for (int i = 0; i < 20; ++i) {
    while (pool.idle() < 3) std::this_thread::yield();
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    pool.Submit([&] {
      std::lock_guard<std::mutex> lock(mu);
      ran_on.insert(std::this_thread::get_id());
      done = true;
      cv.notify_all();
    });
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return done; });
  }
  EXPECT_EQ(ran_on.size(), 1u);
}

TEST(WorkerPoolTest, BusyWorkersQueueTasksInOrderAndAllRun) {
  std::mutex mu;
  std::vector<int> order;
  std::atomic<bool> release{false};
  {
    WorkerPool pool(1);
    pool.Submit([&] {
      while (!release.load()) std::this_thread::yield();
    });
    for (int i = 0; i < 5; ++i) {
      pool.Submit([&, i] {
        std::lock_guard<std::mutex> lock(mu);
        order.push_back(i);
      });
    }
    release = true;
  }  // drains, then joins
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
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
