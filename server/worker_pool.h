// WorkerPool: a fixed set of threads running submitted tasks in FIFO order.
//
// FaceTuneService runs the model calls here instead of on gRPC's callback
// threads, so that those stay free for admission, health checks and
// cancellation while every worker computes.
//
// A task goes to the worker that became idle last (its caches still hold
// the model), so that sequential calls stay on one thread instead of
// alternating between workers; tasks wait in FIFO order while every worker
// is busy. (With one condition variable for all, glibc wakes the longest
// waiter: at concurrency 1 two workers take turns, and the model runs
// 0.5 ms slower per call, docs/performance.md "Service".)
//
// Thread-safety: Submit() may be called from any thread.
#ifndef FACETUNE_SERVER_WORKER_POOL_H_
#define FACETUNE_SERVER_WORKER_POOL_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace facetune::server {

class WorkerPool {
 public:
  // At least one thread, named "ft-worker-<i>" (i from 0, as `top -H` and
  // `perf` show it); thread i runs `thread_init(i)` (may be empty) once
  // before its first task, e.g. to set per-thread compute settings
  // (OpenMP's thread count is one: libtorch's at::set_num_threads only sets
  // the calling thread's) or to pin it to CPUs (server/cpu_affinity.h).
  explicit WorkerPool(int threads,
                      std::function<void(int worker)> thread_init = {});
  // Runs the tasks already queued, then joins the threads.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void Submit(std::function<void()> task);
  int size() const { return static_cast<int>(threads_.size()); }
  // Workers waiting for a task now.
  int idle() const;

 private:
  struct Worker {
    std::condition_variable cv;
    std::function<void()> task;  // handed over by Submit; empty: none
  };
  void Loop(Worker* self, int index);

  mutable std::mutex mu_;
  std::deque<std::function<void()>> tasks_;  // only while no worker is idle
  std::vector<Worker*> idle_;                // back: the most recently idle
  bool stop_ = false;
  std::function<void(int)> thread_init_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<std::thread> threads_;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_WORKER_POOL_H_
