// Bundles made compact for shipping: the generator's large tensors (the
// default architecture's dense linear maps, ~19 MB of its ~29 MB) stored in
// float16, read back as float32 by FaceModel::Create (bundle format version
// 2, docs/bundle-format.md). The output change this causes is measured by
// `facetune-train compact`, which refuses a bundle that moves more than its
// --max-change-mm.
#ifndef FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_
#define FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/model/bundle.h"

namespace facetune {

// Tensors with fewer elements stay float32: they are a small part of the
// bytes (the spiral convolutions, norms, the MLPs).
inline constexpr int64_t kHalfPrecisionMinElements = 65536;

// `bundle` with every generator parameter of at least `min_elements`
// elements rounded to float16 and named in float16_tensors; everything else
// as it was (a bundle already compacted gains nothing). InvalidArgument when
// the bundle's network cannot be built (as FaceModel::Create), or when a tensor
// to round holds a value outside float16's range (|x| > 65504).
absl::StatusOr<BundleContents> WithHalfPrecisionWeights(
    const BundleContents& bundle,
    int64_t min_elements = kHalfPrecisionMinElements);

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_
