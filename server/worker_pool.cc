#include "server/worker_pool.h"

#include <pthread.h>

#include <algorithm>
#include <string>
#include <utility>

namespace facetune::server {

WorkerPool::WorkerPool(int threads, std::function<void(int)> thread_init)
    : thread_init_(std::move(thread_init)) {
  if (threads < 1) threads = 1;
  workers_.reserve(threads);
  threads_.reserve(threads);
  for (int i = 0; i < threads; ++i) {
    workers_.push_back(std::make_unique<Worker>());
    threads_.emplace_back([this, w = workers_.back().get(), i] { Loop(w, i); });
  }
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  for (auto& w : workers_) w->cv.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::Submit(std::function<void()> task) {
  Worker* w = nullptr;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (idle_.empty()) {
      tasks_.push_back(std::move(task));
      return;  // a busy worker takes it when it finishes
    }
    w = idle_.back();
    idle_.pop_back();
    w->task = std::move(task);
  }
  w->cv.notify_one();
}

int WorkerPool::idle() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(idle_.size());
}

void WorkerPool::Loop(Worker* self, int index) {
  const std::string name = "ft-worker-" + std::to_string(index);
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
  if (thread_init_) thread_init_(index);
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    std::function<void()> task;
    if (self->task) {
      task = std::move(self->task);
      self->task = nullptr;
    } else if (!tasks_.empty()) {
      task = std::move(tasks_.front());
      tasks_.pop_front();
    } else if (stop_) {
      return;  // stopping and drained
    } else {
      idle_.push_back(self);
      self->cv.wait(lock, [&] { return self->task != nullptr || stop_; });
      if (!self->task) {  // stopping: leave the idle list
        idle_.erase(std::find(idle_.begin(), idle_.end(), self));
      }
      continue;
    }
    lock.unlock();
    task();
    lock.lock();
  }
}

}  // namespace facetune::server
