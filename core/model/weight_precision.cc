#include "core/model/weight_precision.h"

#include <torch/serialize.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/model/generator_loading.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

// The generator's floating-point tensors by name: parameters, and buffers
// (the linear path's dense maps); index buffers (spirals, sampling) are
// integers and not listed.
std::vector<std::pair<std::string, at::Tensor>> FloatTensors(Generator& g) {
  std::vector<std::pair<std::string, at::Tensor>> out;
  auto add = [&](const std::string& name, const at::Tensor& t) {
    if (t.scalar_type() == at::kFloat || t.scalar_type() == at::kHalf) {
      out.emplace_back(name, t);
    }
  };
  for (auto& p : g->named_parameters(/*recurse=*/true)) add(p.key(), p.value());
  for (auto& b : g->named_buffers(/*recurse=*/true)) add(b.key(), b.value());
  return out;
}

// x rounded to `drop` fewer mantissa bits, to nearest, ties to even; the
// exponent carries when the mantissa overflows (which stays finite below
// float's largest binade).
float RoundMantissa(float x, int drop) {
  if (drop == 0 || !std::isfinite(x)) return x;
  uint32_t u;
  std::memcpy(&u, &x, 4);
  const uint32_t half = (uint32_t{1} << (drop - 1)) - 1;
  u += half + ((u >> drop) & 1);
  u &= ~((uint32_t{1} << drop) - 1);
  float y;
  std::memcpy(&y, &u, 4);
  return y;
}

absl::StatusOr<Generator> Load(const BundleContents& bundle) {
  ASSIGN_OR_RETURN(auto topology, internal::LoadTopology(bundle));
  return internal::LoadGenerator(bundle, topology);
}

}  // namespace

absl::StatusOr<std::vector<std::string>> Float16Candidates(
    const BundleContents& bundle, int64_t min_elements) {
  ASSIGN_OR_RETURN(Generator g, Load(bundle));
  std::vector<std::string> names;
  for (const auto& [name, t] : FloatTensors(g)) {
    if (t.numel() >= min_elements) names.push_back(name);
  }
  return names;
}

absl::StatusOr<BundleContents> WithFloat16Tensors(
    const BundleContents& bundle, const std::vector<std::string>& names) {
  ASSIGN_OR_RETURN(Generator g, Load(bundle));
  return internal::Guarded(
      absl::StatusCode::kInvalidArgument, "float16 weights",
      [&]() -> absl::StatusOr<BundleContents> {
        torch::NoGradGuard no_grad;
        std::vector<std::string> listed = bundle.float16_tensors;
        for (const std::string& n : names) {
          if (std::find(listed.begin(), listed.end(), n) == listed.end()) {
            listed.push_back(n);
          }
        }
        std::vector<std::pair<std::string, at::Tensor>> tensors =
            FloatTensors(g);
        for (const std::string& n : listed) {
          auto it = std::find_if(tensors.begin(), tensors.end(),
                                 [&](const auto& t) { return t.first == n; });
          if (it == tensors.end()) {
            return absl::InvalidArgumentError(absl::StrCat(
                n, " is not a floating-point tensor of the generator"));
          }
          at::Tensor& t = it->second;
          if (t.abs().max().item<float>() > 65504.0f) {
            return absl::InvalidArgumentError(
                absl::StrCat(n, " holds a value outside float16's range"));
          }
          t.set_data(t.to(at::kHalf));
        }
        std::ostringstream out;
        torch::save(g, out);
        BundleContents half = bundle;
        half.generator_weights = out.str();
        half.float16_tensors = std::move(listed);
        return half;
      });
}

absl::StatusOr<BundleContents> WithHalfPrecisionWeights(
    const BundleContents& bundle, int64_t min_elements) {
  ASSIGN_OR_RETURN(const std::vector<std::string> names,
                   Float16Candidates(bundle, min_elements));
  return WithFloat16Tensors(bundle, names);
}

absl::StatusOr<BundleContents> WithRoundedFloat32Tensors(
    const BundleContents& bundle, const std::vector<std::string>& names,
    int mantissa_bits) {
  if (mantissa_bits < 0 || mantissa_bits > 23) {
    return absl::InvalidArgumentError(
        absl::StrCat("mantissa bits ", mantissa_bits, " outside [0, 23]"));
  }
  ASSIGN_OR_RETURN(Generator g, Load(bundle));
  return internal::Guarded(
      absl::StatusCode::kInvalidArgument, "rounded float32 weights",
      [&]() -> absl::StatusOr<BundleContents> {
        torch::NoGradGuard no_grad;
        std::vector<std::pair<std::string, at::Tensor>> tensors =
            FloatTensors(g);
        const std::vector<std::string>& half = bundle.float16_tensors;
        for (const std::string& n : names) {
          auto it = std::find_if(tensors.begin(), tensors.end(),
                                 [&](const auto& t) { return t.first == n; });
          if (it == tensors.end() ||
              std::find(half.begin(), half.end(), n) != half.end()) {
            return absl::InvalidArgumentError(
                absl::StrCat(n, " is not a float32 tensor of the generator"));
          }
          at::Tensor t = it->second.contiguous();
          float* x = t.data_ptr<float>();
          for (int64_t i = 0; i < t.numel(); ++i) {
            x[i] = RoundMantissa(x[i], 23 - mantissa_bits);
          }
          it->second.set_data(t);
        }
        // Loading turned the float16 tensors into float32; they are saved
        // as they were stored.
        for (auto& [name, t] : tensors) {
          if (std::find(half.begin(), half.end(), name) != half.end()) {
            t.set_data(t.to(at::kHalf));
          }
        }
        std::ostringstream out;
        torch::save(g, out);
        BundleContents rounded = bundle;
        rounded.generator_weights = out.str();
        return rounded;
      });
}

}  // namespace facetune
