// ParallelFor: runs fn(i) for i in [0, n) on up to `threads` std::threads
// (the calling thread is one of them). Work is handed out one index at a time.
// fn must be safe to call concurrently for different i.
#ifndef FACETUNE_CORE_UTIL_PARALLEL_H_
#define FACETUNE_CORE_UTIL_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace facetune {

template <typename Fn>
void ParallelFor(int64_t n, int threads, Fn&& fn) {
  std::atomic<int64_t> next{0};
  auto worker = [&]() {
    for (int64_t i = next.fetch_add(1); i < n; i = next.fetch_add(1)) fn(i);
  };
  const int extra =
      static_cast<int>(std::max<int64_t>(0, std::min<int64_t>(threads, n) - 1));
  std::vector<std::thread> pool;
  pool.reserve(extra);
  for (int t = 0; t < extra; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
}

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_PARALLEL_H_
