// WorkerPool: a fixed set of threads running submitted tasks in FIFO order.
//
// FaceTuneService runs the model calls here instead of on gRPC's callback
// threads, so that those stay free for admission, health checks and
// cancellation while every worker computes.
//
// Thread-safety: Submit() may be called from any thread.
#ifndef FACETUNE_SERVER_WORKER_POOL_H_
#define FACETUNE_SERVER_WORKER_POOL_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace facetune::server {

class WorkerPool {
 public:
  // At least one thread; each runs `thread_init` (may be empty) once before
  // its first task, e.g. to set per-thread compute settings (OpenMP's thread
  // count is one: libtorch's at::set_num_threads only sets the calling
  // thread's).
  explicit WorkerPool(int threads, std::function<void()> thread_init = {});
  // Runs the tasks already queued, then joins the threads.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void Submit(std::function<void()> task);
  int size() const { return static_cast<int>(threads_.size()); }

 private:
  void Loop(const std::function<void()>& thread_init);

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
  std::function<void()> thread_init_;
  std::vector<std::thread> threads_;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_WORKER_POOL_H_
