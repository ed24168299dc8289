// Progress of a `facetune batch` run on a stream (stderr in the CLI).
//
// kLines prints one line per finished job:
//   "[3/10] ok a.obj -> out/a.obj (41 ms)", "[4/10] skipped b.obj (out/b.obj
//   exists)", "[5/10] FAILED jobs.csv:4 (c.obj): NOT_FOUND: message".
// kBar (for a terminal) redraws one line, at most every 100 ms and always
// after the last job and after a failure, with a bar, counts, rate and ETA:
//   "\r\033[K[####....] 3/10  ok 2  failed 1  skipped 0  4.2 jobs/s
//   elapsed 0:01  ETA 0:02", and prints each failure above it.
// kNone prints nothing.
#ifndef FACETUNE_CLIENT_PROGRESS_H_
#define FACETUNE_CLIENT_PROGRESS_H_

#include <chrono>
#include <ostream>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "client/batch_spec.h"

namespace facetune::client {

enum class ProgressStyle { kNone, kLines, kBar };

// Thread-safe: Done may be called from every worker at once.
class BatchProgress {
 public:
  enum class Outcome { kOk, kFailed, kSkipped };

  // `total` jobs; a bar of `bar_width` characters (at least 5). The clock
  // of the rate and the ETA starts here.
  BatchProgress(ProgressStyle style, int total, int bar_width,
                std::ostream& out);

  // One job finished: `status` is its error when kFailed, `seconds` its
  // time when kOk.
  void Done(const BatchJob& job, Outcome outcome, const absl::Status& status,
            double seconds);

  // After the last job: the bar's final state and a newline.
  void Finish();

 private:
  using Clock = std::chrono::steady_clock;

  void DrawBar(int done) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const ProgressStyle style_;
  const int total_;
  const int bar_width_;
  std::ostream& out_;
  const Clock::time_point start_;
  absl::Mutex mu_;
  int ok_ ABSL_GUARDED_BY(mu_) = 0;
  int failed_ ABSL_GUARDED_BY(mu_) = 0;
  int skipped_ ABSL_GUARDED_BY(mu_) = 0;
  Clock::time_point last_draw_ ABSL_GUARDED_BY(mu_);
  bool drawn_final_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace facetune::client

#endif  // FACETUNE_CLIENT_PROGRESS_H_
