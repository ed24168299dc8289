// MemoryBudget: the bytes that the calls a server has admitted may hold at
// once (their requests, decoded meshes, the model's working tensors and the
// replies), so that a burst of large calls is answered RESOURCE_EXHAUSTED
// instead of growing the process past its memory limit.
//
// A call reserves an estimate of what it will hold when it is admitted (its
// request's bytes) and again once its model is known (the working memory of
// its batch, see FaceTuneService); each Reservation gives its bytes back when
// it is destroyed. The estimate is an upper bound measured for the served
// architectures (server/README.md, "Memory").
//
// Thread-safety: Reserve() and the accessors may be called concurrently; a
// Reservation may be destroyed on any thread.
#ifndef FACETUNE_SERVER_MEMORY_BUDGET_H_
#define FACETUNE_SERVER_MEMORY_BUDGET_H_

#include <atomic>
#include <cstdint>

#include "absl/status/statusor.h"

namespace facetune::server {

class MemoryBudget {
 public:
  // Bytes held by one call until it is destroyed or moved from.
  class Reservation {
   public:
    Reservation() = default;
    Reservation(Reservation&& other) noexcept;
    Reservation& operator=(Reservation&& other) noexcept;
    Reservation(const Reservation&) = delete;
    Reservation& operator=(const Reservation&) = delete;
    ~Reservation();

    int64_t bytes() const { return bytes_; }

   private:
    friend class MemoryBudget;
    Reservation(MemoryBudget* budget, int64_t bytes)
        : budget_(budget), bytes_(bytes) {}
    void Release();

    MemoryBudget* budget_ = nullptr;
    int64_t bytes_ = 0;
  };

  // `capacity_bytes` > 0.
  explicit MemoryBudget(int64_t capacity_bytes);
  MemoryBudget(const MemoryBudget&) = delete;
  MemoryBudget& operator=(const MemoryBudget&) = delete;

  // Reserves `bytes` (>= 0) when they fit beside what is reserved now;
  // RESOURCE_EXHAUSTED (retry with backoff, or send a smaller batch) when
  // they do not. `what` names the need in the message (e.g. "the request").
  absl::StatusOr<Reservation> Reserve(int64_t bytes, const char* what);

  int64_t capacity() const { return capacity_; }
  int64_t in_use() const { return in_use_.load(); }

 private:
  const int64_t capacity_;
  std::atomic<int64_t> in_use_{0};
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_MEMORY_BUDGET_H_
