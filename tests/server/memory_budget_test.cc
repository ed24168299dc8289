#include "server/memory_budget.h"

#include <thread>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace facetune::server {
namespace {

using ::testing::HasSubstr;

TEST(MemoryBudgetTest, ReservesUpToCapacityAndReleasesOnDestruction) {
  MemoryBudget budget(100);
  absl::StatusOr<MemoryBudget::Reservation> a = budget.Reserve(60, "a");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(budget.in_use(), 60);
  absl::StatusOr<MemoryBudget::Reservation> b = budget.Reserve(50, "the batch");
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(b.status().message(), HasSubstr("the batch needs"));
  EXPECT_EQ(budget.in_use(), 60);
  { MemoryBudget::Reservation gone = *std::move(a); }
  EXPECT_EQ(budget.in_use(), 0);
  EXPECT_TRUE(budget.Reserve(100, "all").ok());
  EXPECT_EQ(budget.in_use(), 0);  // the temporary released it
}

TEST(MemoryBudgetTest, MoveTransfersTheBytesOnce) {
  MemoryBudget budget(10);
  MemoryBudget::Reservation r = *budget.Reserve(4, "r");
  MemoryBudget::Reservation s = std::move(r);
  EXPECT_EQ(r.bytes(), 0);  // NOLINT(bugprone-use-after-move): moved-from
  EXPECT_EQ(s.bytes(), 4);
  r = std::move(s);
  EXPECT_EQ(budget.in_use(), 4);
  r = MemoryBudget::Reservation();
  EXPECT_EQ(budget.in_use(), 0);
}

TEST(MemoryBudgetTest, ConcurrentReservationsNeverExceedCapacity) {
  MemoryBudget budget(1000);
  std::vector<std::thread> threads;
  std::atomic<bool> exceeded{false};
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 2000; ++i) {
        absl::StatusOr<MemoryBudget::Reservation> r = budget.Reserve(300, "x");
        if (budget.in_use() > budget.capacity()) exceeded = true;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_FALSE(exceeded.load());
  EXPECT_EQ(budget.in_use(), 0);
}

}  // namespace
}  // namespace facetune::server
