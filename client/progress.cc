#include "client/progress.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace facetune::client {
namespace {

// "m:ss" or "h:mm:ss"; "--:--" when unknown (negative or not finite).
std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld:%02lld",
                  static_cast<long long>(s / 3600),
                  static_cast<long long>(s / 60 % 60),
                  static_cast<long long>(s % 60));
  } else {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld",
                  static_cast<long long>(s / 60),
                  static_cast<long long>(s % 60));
  }
  return buf;
}

}  // namespace

BatchProgress::BatchProgress(ProgressStyle style, int total, int bar_width,
                             std::ostream& out)
    : style_(style),
      total_(total),
      bar_width_(std::max(bar_width, 5)),
      out_(out),
      start_(Clock::now()) {}

void BatchProgress::Done(const BatchJob& job, Outcome outcome,
                         const absl::Status& status, double seconds) {
  absl::MutexLock lock(&mu_);
  switch (outcome) {
    case Outcome::kOk:
      ++ok_;
      break;
    case Outcome::kFailed:
      ++failed_;
      break;
    case Outcome::kSkipped:
      ++skipped_;
      break;
  }
  const int done = ok_ + failed_ + skipped_;
  if (style_ == ProgressStyle::kLines) {
    out_ << "[" << done << "/" << total_ << "] ";
    if (outcome == Outcome::kOk) {
      char ms[32];
      std::snprintf(ms, sizeof(ms), "%.0f ms", seconds * 1e3);
      out_ << "ok " << job.input << " -> " << job.output << " (" << ms << ")\n";
    } else if (outcome == Outcome::kSkipped) {
      out_ << "skipped " << job.input << " (" << job.output << " exists)\n";
    } else {
      out_ << "FAILED " << job.origin << " (" << job.input
           << "): " << absl::StatusCodeToString(status.code()) << ": "
           << status.message() << "\n";
    }
    out_.flush();
  } else if (style_ == ProgressStyle::kBar) {
    if (outcome == Outcome::kFailed) {
      out_ << "\r\033[K"
           << "FAILED " << job.origin << " (" << job.input
           << "): " << absl::StatusCodeToString(status.code()) << ": "
           << status.message() << "\n";
    }
    const auto now = Clock::now();
    if (done == total_ || outcome == Outcome::kFailed ||
        now - last_draw_ > std::chrono::milliseconds(100)) {
      last_draw_ = now;
      DrawBar(done);
      drawn_final_ = done == total_;
    }
  }
}

void BatchProgress::Finish() {
  absl::MutexLock lock(&mu_);
  if (style_ == ProgressStyle::kBar) {
    if (!drawn_final_) DrawBar(ok_ + failed_ + skipped_);
    out_ << "\n";
    out_.flush();
  }
}

void BatchProgress::DrawBar(int done) {
  const double elapsed =
      std::chrono::duration<double>(Clock::now() - start_).count();
  const int processed = ok_ + failed_;
  const double rate = elapsed > 0 ? processed / elapsed : 0;
  const int remaining = total_ - done;
  const double eta = processed > 0 ? remaining * (elapsed / processed) : -1.0;
  const int filled =
      total_ > 0
          ? static_cast<int>(static_cast<int64_t>(bar_width_) * done / total_)
          : bar_width_;
  std::string bar(filled, '#');
  bar.append(bar_width_ - filled, '.');
  char line[256];
  std::snprintf(line, sizeof(line),
                "\r\033[K[%s] %d/%d  ok %d  failed %d  skipped %d  "
                "%.1f jobs/s  elapsed %s  ETA %s",
                bar.c_str(), done, total_, ok_, failed_, skipped_, rate,
                FormatDuration(elapsed).c_str(),
                remaining == 0 ? "0:00" : FormatDuration(eta).c_str());
  out_ << line;
  out_.flush();
}

}  // namespace facetune::client
