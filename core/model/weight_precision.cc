#include "core/model/weight_precision.h"

#include <torch/serialize.h>

#include <algorithm>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/model/generator_loading.h"
#include "core/util/status_macros.h"

namespace facetune {

absl::StatusOr<BundleContents> WithHalfPrecisionWeights(
    const BundleContents& bundle, int64_t min_elements) {
  ASSIGN_OR_RETURN(auto topology, internal::LoadTopology(bundle));
  ASSIGN_OR_RETURN(Generator g, internal::LoadGenerator(bundle, topology));
  return internal::Guarded(
      absl::StatusCode::kInvalidArgument, "float16 weights",
      [&]() -> absl::StatusOr<BundleContents> {
        torch::NoGradGuard no_grad;
        std::vector<std::string> names = bundle.float16_tensors;
        // The linear path's dense maps are buffers, the rest parameters.
        std::vector<std::pair<std::string, at::Tensor>> tensors;
        for (auto& p : g->named_parameters(/*recurse=*/true)) {
          tensors.emplace_back(p.key(), p.value());
        }
        for (auto& b : g->named_buffers(/*recurse=*/true)) {
          tensors.emplace_back(b.key(), b.value());
        }
        for (auto& [key, t] : tensors) {
          const bool listed =
              std::find(names.begin(), names.end(), key) != names.end();
          // Index buffers (spirals, sampling) are integers and stay so.
          if (t.scalar_type() != at::kFloat && t.scalar_type() != at::kHalf) {
            continue;
          }
          if (!listed && t.numel() < min_elements) continue;
          if (t.abs().max().item<float>() > 65504.0f) {
            return absl::InvalidArgumentError(
                absl::StrCat(key, " holds a value outside float16's range"));
          }
          t.set_data(t.to(at::kHalf));
          if (!listed) names.push_back(key);
        }
        std::ostringstream out;
        torch::save(g, out);
        BundleContents half = bundle;
        half.generator_weights = out.str();
        half.float16_tensors = std::move(names);
        return half;
      });
}

}  // namespace facetune
