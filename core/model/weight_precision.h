// Bundles made compact for shipping: the generator's large tensors (the
// default architecture's dense linear maps, ~19 MB of its ~29 MB) stored in
// float16, read back as float32 by FaceModel::Create (bundle format version
// 2, docs/bundle-format.md). The output change this causes is measured by
// `facetune-train compact`, which refuses a bundle that moves more than its
// --max-change-mm.
#ifndef FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_
#define FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/model/bundle.h"

namespace facetune {

// Tensors with fewer elements stay float32: they are a small part of the
// bytes (the spiral convolutions, norms, the MLPs).
inline constexpr int64_t kHalfPrecisionMinElements = 65536;

// The floating-point generator tensors (parameters and buffers) of at least
// `min_elements` elements, by name: what WithHalfPrecisionWeights rounds.
absl::StatusOr<std::vector<std::string>> Float16Candidates(
    const BundleContents& bundle,
    int64_t min_elements = kHalfPrecisionMinElements);

// `bundle` with the named tensors (and those already listed) stored as
// float16 and listed in float16_tensors. InvalidArgument for a name that is
// not a floating-point tensor of the generator, a value outside float16's
// range (|x| > 65504), or a network that cannot be built.
absl::StatusOr<BundleContents> WithFloat16Tensors(
    const BundleContents& bundle, const std::vector<std::string>& names);

// `bundle` with every generator parameter of at least `min_elements`
// elements rounded to float16 and named in float16_tensors; everything else
// as it was (a bundle already compacted gains nothing). InvalidArgument when
// the bundle's network cannot be built (as FaceModel::Create), or when a tensor
// to round holds a value outside float16's range (|x| > 65504).
absl::StatusOr<BundleContents> WithHalfPrecisionWeights(
    const BundleContents& bundle,
    int64_t min_elements = kHalfPrecisionMinElements);

// `bundle` with the named float32 tensors' values rounded (to nearest, ties
// to even) to `mantissa_bits` explicit mantissa bits of float32's 23: still
// float32, so nothing reads them differently, but their low bytes are zero
// and a compressed bundle (BundleContents::compressed) stores them in
// nothing. 15 bits: a relative error of at most 2^-16, 1/32 of float16's.
// InvalidArgument for a name that is not a float32 tensor of the generator
// (a float16 one included), bits outside [0, 23], or a network that cannot
// be built.
absl::StatusOr<BundleContents> WithRoundedFloat32Tensors(
    const BundleContents& bundle, const std::vector<std::string>& names,
    int mantissa_bits);

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_WEIGHT_PRECISION_H_
