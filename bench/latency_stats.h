// Latency statistics of facetune-loadgen: exact nearest-rank percentiles
// from every sample, and a log-bucket histogram for the JSON report.
#ifndef FACETUNE_BENCH_LATENCY_STATS_H_
#define FACETUNE_BENCH_LATENCY_STATS_H_

#include <chrono>
#include <cmath>
#include <cstdint>
#include <vector>

#include "nlohmann/json.hpp"

namespace facetune::bench {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

inline double Ms(Clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// `seconds` as a Clock duration.
inline Clock::duration Seconds(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(seconds));
}

// Nearest-rank percentile of sorted samples; NaN when empty.
double Percentile(const std::vector<double>& sorted, double p);

// NaN when empty.
double Median(std::vector<double> v);

struct Summary {
  int64_t count = 0;
  double mean = std::nan(""), p50 = std::nan(""), p90 = std::nan(""),
         p99 = std::nan(""), max = std::nan(""), min = std::nan("");
};

Summary Summarize(std::vector<double> v);

// {count, mean_ms, p50_ms, p90_ms, p99_ms, min_ms, max_ms}; NaN as null.
Json SummaryJson(const Summary& s);

// Log buckets, 10 per decade from 0.1 ms: upper bounds 0.1 * 10^(k/10) ms
// (~26% wide). Returns the non-empty buckets as [{le_ms, count}], the last
// one unbounded ("+Inf") past 100 s.
Json Histogram(const std::vector<double>& samples);

}  // namespace facetune::bench

#endif  // FACETUNE_BENCH_LATENCY_STATS_H_
