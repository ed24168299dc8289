#include "trainer/training_data.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <unordered_map>

#include "core/topology/laplacian.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

torch::Tensor Avd(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).norm(2, 2).mean();
}

torch::Tensor ToTensor(const Positions& p) {
  return torch::from_blob(const_cast<float*>(p.data()), {p.rows(), 3},
                          torch::kFloat)
      .clone();
}

}  // namespace

absl::StatusOr<TrainingData> MakeTrainingData(
    const Dataset& dataset, const std::vector<int>& train_subjects,
    std::shared_ptr<const NetTopology> topology,
    const std::vector<int>& excluded_classes) {
  std::vector<int> idx;
  for (int i : dataset.SamplesOf(train_subjects)) {
    if (std::find(excluded_classes.begin(), excluded_classes.end(),
                  dataset.samples[i].expression) == excluded_classes.end()) {
      idx.push_back(i);
    }
  }
  if (idx.empty()) return absl::InvalidArgumentError("no training samples");
  const int64_t v = dataset.topology.num_vertices();
  if (topology->sizes[0] != v) {
    return absl::InvalidArgumentError("topology does not match the dataset");
  }
  TrainingData d;
  d.topology = std::move(topology);
  d.template_mesh = dataset.topology;
  d.num_classes = static_cast<int64_t>(dataset.expressions.size());
  d.positions = torch::empty({static_cast<int64_t>(idx.size()), v, 3});
  d.labels = torch::empty({static_cast<int64_t>(idx.size())}, torch::kLong);
  d.subjects = torch::empty({static_cast<int64_t>(idx.size())}, torch::kLong);
  d.pair_index =
      torch::full({static_cast<int64_t>(train_subjects.size()), d.num_classes},
                  -1, torch::kLong);
  std::unordered_map<int, int64_t> local;
  for (size_t i = 0; i < train_subjects.size(); ++i) {
    local[train_subjects[i]] = static_cast<int64_t>(i);
  }
  auto labels = d.labels.accessor<int64_t, 1>();
  auto subjects = d.subjects.accessor<int64_t, 1>();
  auto pairs = d.pair_index.accessor<int64_t, 2>();
  for (size_t i = 0; i < idx.size(); ++i) {
    const FaceSample& s = dataset.samples[idx[i]];
    const auto k = static_cast<int64_t>(i);
    std::memcpy(d.positions[k].data_ptr<float>(), s.positions.data(),
                sizeof(float) * v * 3);
    labels[k] = s.expression;
    subjects[k] = local.at(s.subject);
    // Sequences (CoMA) hold many frames of a class: keep the first.
    if (pairs[subjects[k]][s.expression] < 0)
      pairs[subjects[k]][s.expression] = k;
  }
  ASSIGN_OR_RETURN(const VertexStats stats,
                   ComputeVertexStats(dataset, train_subjects));
  d.mean = ToTensor(stats.mean);
  d.std = ToTensor(stats.std);
  ASSIGN_OR_RETURN(const UniformLaplacian lap,
                   UniformLaplacian::Create(dataset.topology));
  ASSIGN_OR_RETURN(d.laplacian, MakeCsr(lap.AsSparseOp()));
  return d;
}

torch::Tensor PairClassWeights(const TrainingData& data, double p) {
  const int64_t k = data.num_classes;
  if (p == 0 || k < 2) return torch::ones({k});
  torch::NoGradGuard ng;
  auto pairs = data.pair_index.accessor<int64_t, 2>();
  std::vector<double> m(k, 0.0);
  std::vector<int64_t> n(k, 0);
  for (int64_t s = 0; s < data.pair_index.size(0); ++s) {
    if (pairs[s][0] < 0) continue;  // no neutral for this subject
    const torch::Tensor neutral = data.positions[pairs[s][0]];
    for (int64_t c = 1; c < k; ++c) {
      if (pairs[s][c] < 0) continue;
      m[c] +=
          Avd(data.positions[pairs[s][c]].unsqueeze(0), neutral.unsqueeze(0))
              .item<double>();
      ++n[c];
    }
  }
  double mean = 0;
  int64_t classes = 0;
  for (int64_t c = 1; c < k; ++c) {
    if (n[c] == 0) continue;
    m[c] /= n[c];
    mean += m[c];
    ++classes;
  }
  if (classes == 0) return torch::ones({k});
  mean /= classes;
  std::vector<float> w(k, 1.0f);
  double total = 0;
  for (int64_t c = 0; c < k; ++c) {
    const double mc = (c == 0 || n[c] == 0 || m[c] <= 0) ? mean : m[c];
    w[c] = static_cast<float>(std::pow(mc / mean, -p));
    total += w[c];
  }
  for (float& x : w) x = static_cast<float>(x * k / total);
  return torch::tensor(w);
}

}  // namespace facetune::trainer
