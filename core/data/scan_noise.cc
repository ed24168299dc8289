#include "core/data/scan_noise.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace facetune {
namespace {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

}  // namespace

uint64_t ScanNoiseSeed(uint64_t dataset_seed, int subject, int expression) {
  const uint64_t base = SplitMix64(dataset_seed ^ 0x5ca7a5ca7a5ca7a5ull);
  return SplitMix64(base + (static_cast<uint64_t>(subject) << 16) +
                    static_cast<uint64_t>(expression));
}

ScanNoise DrawScanNoise(const Positions& at, const ScanNoiseOptions& options,
                        uint64_t seed) {
  const int64_t num_v = at.rows();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  ScanNoise n;
  n.white.resize(num_v, 3);
  for (int64_t v = 0; v < num_v; ++v) {
    for (int c = 0; c < 3; ++c) n.white(v, c) = options.sigma_mm * normal(rng);
  }
  n.field = Eigen::MatrixXd::Zero(num_v, 3);
  const int waves = std::max(1, options.waves);
  const double k = 2.0 * M_PI / options.wavelength_mm;
  const double amplitude = options.field_mm * std::sqrt(2.0 / waves);
  for (int c = 0; c < 3; ++c) {
    for (int w = 0; w < waves; ++w) {
      Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
      u = k * u.normalized();
      const double phi = phase(rng);
      for (int64_t v = 0; v < num_v; ++v) {
        n.field(v, c) +=
            amplitude * std::cos(u.dot(at.row(v).cast<double>()) + phi);
      }
    }
  }
  return n;
}

void AddScanNoise(const ScanNoiseOptions& options, uint64_t seed,
                  Positions* positions) {
  const ScanNoise n = DrawScanNoise(*positions, options, seed);
  *positions = (positions->cast<double>() + n.white + n.field).cast<float>();
}

}  // namespace facetune
