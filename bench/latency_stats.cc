#include "bench/latency_stats.h"

#include <algorithm>

namespace facetune::bench {

double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::nan("");
  const double rank = std::ceil(p / 100.0 * static_cast<double>(sorted.size()));
  const size_t i = static_cast<size_t>(std::max(1.0, rank)) - 1;
  return sorted[std::min(i, sorted.size() - 1)];
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return std::nan("");
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Summary Summarize(std::vector<double> v) {
  Summary s;
  s.count = static_cast<int64_t>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = Percentile(v, 50);
  s.p90 = Percentile(v, 90);
  s.p99 = Percentile(v, 99);
  s.min = v.front();
  s.max = v.back();
  return s;
}

Json SummaryJson(const Summary& s) {
  auto num = [](double x) { return std::isnan(x) ? Json(nullptr) : Json(x); };
  return Json{{"count", s.count},     {"mean_ms", num(s.mean)},
              {"p50_ms", num(s.p50)}, {"p90_ms", num(s.p90)},
              {"p99_ms", num(s.p99)}, {"min_ms", num(s.min)},
              {"max_ms", num(s.max)}};
}

Json Histogram(const std::vector<double>& samples) {
  constexpr int kBuckets = 61;  // 0.1 ms .. 100 s
  std::vector<int64_t> counts(kBuckets + 1, 0);
  for (double x : samples) {
    int k =
        x <= 0.1
            ? 0
            : static_cast<int>(std::ceil(10.0 * std::log10(x / 0.1) - 1e-9));
    counts[std::clamp(k, 0, kBuckets)]++;
  }
  Json out = Json::array();
  for (int k = 0; k <= kBuckets; ++k) {
    if (counts[k] == 0) continue;
    Json le =
        k == kBuckets ? Json("+Inf") : Json(0.1 * std::pow(10.0, k / 10.0));
    out.push_back(Json{{"le_ms", le}, {"count", counts[k]}});
  }
  return out;
}

}  // namespace facetune::bench
