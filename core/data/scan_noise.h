// Scan-like noise for the ict-coupled benchmark's noisy variant
// (`facetune-train synth --noise-mm M`, docs/dataset.md "Variants"): every
// coordinate gets independent Gaussian noise of sd M plus a smooth random
// field of sd 2M per coordinate whose waves are ~30 mm long, the low-frequency
// error of a structured-light scan's registration.
//
// The field is a sum of plane waves: for each coordinate c and wave k, a
// direction u_ck uniform on the sphere and a phase phi_ck uniform in
// [0, 2 pi), field_c(p) = F sqrt(2/K) sum_k cos(2 pi u_ck . p / L + phi_ck):
// stationary, per-coordinate sd F, correlation sin(kr)/(kr) at distance r
// (k = 2 pi / L): 0.94 at 3 mm, 0 at L/2 = 15 mm. It is evaluated at the
// clean mesh's own vertex positions.
#ifndef FACETUNE_CORE_DATA_SCAN_NOISE_H_
#define FACETUNE_CORE_DATA_SCAN_NOISE_H_

#include <Eigen/Core>
#include <cstdint>

#include "core/mesh/mesh.h"

namespace facetune {

struct ScanNoiseOptions {
  double sigma_mm = 0.1;        // sd of the independent per-coordinate part
  double field_mm = 0.2;        // per-coordinate sd of the smooth field
  double wavelength_mm = 30.0;  // L
  int waves = 16;               // K per coordinate
};

// The two parts separately (tests check each), [V, 3] mm.
struct ScanNoise {
  Eigen::MatrixXd white;
  Eigen::MatrixXd field;
};

// Deterministic in (options, seed); `at` gives the positions at which the
// field is evaluated.
ScanNoise DrawScanNoise(const Positions& at, const ScanNoiseOptions& options,
                        uint64_t seed);

// `positions` + white + field, rounded to float32.
void AddScanNoise(const ScanNoiseOptions& options, uint64_t seed,
                  Positions* positions);

// The seed of one mesh's noise: independent per (dataset seed, subject,
// expression) and independent of the seeds the identities are drawn with.
uint64_t ScanNoiseSeed(uint64_t dataset_seed, int subject, int expression);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_SCAN_NOISE_H_
