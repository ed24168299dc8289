// ResolveThreadCounts: facetune-server's --workers / --threads defaults.
#include "server/thread_defaults.h"

#include <gtest/gtest.h>

namespace facetune::server {
namespace {

void ExpectCounts(int cpus, int workers_flag, int threads_flag, int workers,
                  int threads) {
  const ThreadCounts c = ResolveThreadCounts(cpus, workers_flag, threads_flag);
  EXPECT_EQ(c.workers, workers)
      << "cpus " << cpus << ", --workers " << workers_flag << ", --threads "
      << threads_flag;
  EXPECT_EQ(c.threads, threads)
      << "cpus " << cpus << ", --workers " << workers_flag << ", --threads "
      << threads_flag;
}

TEST(ServerThreadDefaultsTest, DefaultsGiveOneWorkerPerCpuWithOneThread) {
  ExpectCounts(1, 0, 0, 1, 1);
  ExpectCounts(2, 0, 0, 2, 1);  // was 2 workers x 2 threads: oversubscribed
  ExpectCounts(4, 0, 0, 4, 1);
  ExpectCounts(64, 0, 0, 64, 1);
}

TEST(ServerThreadDefaultsTest, ThreadsDefaultToTheCpusPerWorker) {
  ExpectCounts(8, 2, 0, 2, 4);
  ExpectCounts(8, 3, 0, 3, 2);  // rounded down: 3 x 2 <= 8
  ExpectCounts(2, 2, 0, 2, 1);
  ExpectCounts(2, 4, 0, 4, 1);  // more workers than CPUs: still 1 thread
  ExpectCounts(1, 16, 0, 16, 1);
}

TEST(ServerThreadDefaultsTest, ExplicitValuesAreKept) {
  ExpectCounts(2, 0, 1, 2, 1);
  ExpectCounts(2, 0, 2, 2, 2);  // --threads alone no longer sets the workers
  ExpectCounts(2, 1, 2, 1, 2);
  ExpectCounts(16, 3, 5, 3, 5);
}

TEST(ServerThreadDefaultsTest, NoCpusCountAsOne) {
  ExpectCounts(0, 0, 0, 1, 1);
  ExpectCounts(-1, 0, 0, 1, 1);
  ExpectCounts(0, 2, 0, 2, 1);
}

}  // namespace
}  // namespace facetune::server
