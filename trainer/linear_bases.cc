#include "trainer/linear_bases.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/nn/face_normalization.h"

namespace facetune::trainer {
namespace {

// The first k principal modes of the rows of x [n, d], each scaled to its
// standard deviation (so that the codes of the data are ~ N(0, 1), as the
// spiral networks beside them expect): [min(k, n - 1), d].
torch::Tensor Modes(const torch::Tensor& x, int64_t k, bool centre) {
  const torch::Tensor y = centre ? x - x.mean(0, /*keepdim=*/true) : x;
  const auto [u, s, vh] = torch::linalg_svd(y, /*full_matrices=*/false);
  k = std::min<int64_t>({k, vh.size(0), x.size(0) - 1});
  k = std::max<int64_t>(k, 0);
  const torch::Tensor sd =
      s.narrow(0, 0, k) / std::sqrt(static_cast<double>(x.size(0)));
  return (vh.narrow(0, 0, k) * sd.unsqueeze(1)).contiguous();
}
}  // namespace

std::pair<torch::Tensor, torch::Tensor> LinearBases(
    const TrainingData& data, const TrainOptions& options) {
  torch::NoGradGuard ng;
  const torch::Tensor all = NormalizeFaces(data.positions, data.mean, data.std)
                                .flatten(1);  // [N, 3V]
  // Identities: each subject's neutral when the data has them, else all.
  const torch::Tensor neutral = data.pair_index.select(1, 0);  // [S]
  const bool has_neutral =
      neutral.size(0) >= 2 && neutral.min().item<int64_t>() >= 0;
  const torch::Tensor identity =
      Modes(has_neutral ? all.index_select(0, neutral) : all,
            options.generator.content_dim, /*centre=*/true);
  // Expressions: offsets from the subject's neutral (or from the mean), at
  // most 1024 of them (a fixed stride), without their identity component.
  torch::Tensor base =
      has_neutral ? all.index_select(0, neutral.index_select(0, data.subjects))
                  : all.mean(0, /*keepdim=*/true).expand_as(all);
  const int64_t n = all.size(0), stride = std::max<int64_t>(1, n / 1024);
  const torch::Tensor rows = torch::arange(0, n, stride);
  torch::Tensor offsets = (all - base).index_select(0, rows);
  if (has_neutral) {
    // Drop the subjects' neutrals themselves (zero rows).
    offsets = offsets.index_select(
        0, (data.labels.index_select(0, rows) != 0).nonzero().view({-1}));
  }
  const int64_t style_dim = options.generator.style_dim;
  if (options.class_expression_basis && has_neutral) {
    std::vector<torch::Tensor> means;  // [3V] each
    for (int64_t k = 1;
         k < data.num_classes && static_cast<int64_t>(means.size()) < style_dim;
         ++k) {
      const torch::Tensor idx = (data.labels == k).nonzero().view({-1});
      if (idx.size(0) == 0) continue;
      const torch::Tensor own =
          neutral.index_select(0, data.subjects.index_select(0, idx));
      means.push_back(
          (all.index_select(0, idx) - all.index_select(0, own)).mean(0));
    }
    const torch::Tensor cm = torch::stack(means);  // [k, 3V]
    // What the class means leave of the offsets (least squares), for the
    // remaining dimensions.
    const torch::Tensor coef = torch::linalg_solve(
        cm.matmul(cm.t()), cm.matmul(offsets.t()));  // [k, n]
    const torch::Tensor rest = offsets - coef.t().matmul(cm);
    const int64_t left = style_dim - cm.size(0);
    if (left <= 0) return {identity, cm.contiguous()};
    return {identity, torch::cat({cm, Modes(rest, left, /*centre=*/false)})};
  }
  // Offsets are not centred: their mean is part of every expression.
  return {identity, Modes(offsets, style_dim, /*centre=*/false)};
}

}  // namespace facetune::trainer
