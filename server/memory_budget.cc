#include "server/memory_budget.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace facetune::server {
namespace {

constexpr double kMiB = 1 << 20;

std::string MiB(int64_t bytes) {
  return absl::StrCat(static_cast<int64_t>(bytes / kMiB * 10 + 0.5) / 10.0,
                      " MiB");
}

}  // namespace

MemoryBudget::Reservation::Reservation(Reservation&& other) noexcept
    : budget_(std::exchange(other.budget_, nullptr)),
      bytes_(std::exchange(other.bytes_, 0)) {}

MemoryBudget::Reservation& MemoryBudget::Reservation::operator=(
    Reservation&& other) noexcept {
  if (this != &other) {
    Release();
    budget_ = std::exchange(other.budget_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
  }
  return *this;
}

MemoryBudget::Reservation::~Reservation() { Release(); }

void MemoryBudget::Reservation::Release() {
  if (budget_ != nullptr) budget_->in_use_.fetch_sub(bytes_);
  budget_ = nullptr;
  bytes_ = 0;
}

MemoryBudget::MemoryBudget(int64_t capacity_bytes)
    : capacity_(capacity_bytes) {}

absl::StatusOr<MemoryBudget::Reservation> MemoryBudget::Reserve(
    int64_t bytes, const char* what) {
  int64_t used = in_use_.load();
  do {
    if (bytes > capacity_ - used) {
      return absl::ResourceExhaustedError(absl::StrCat(
          what, " needs ", MiB(bytes),
          " of the server's memory budget for calls, ", MiB(capacity_ - used),
          " of ", MiB(capacity_),
          " are free now; retry with backoff, or send smaller batches"));
    }
  } while (!in_use_.compare_exchange_weak(used, used + bytes));
  return Reservation(this, bytes);
}

}  // namespace facetune::server
