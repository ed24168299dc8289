#include "core/topology/laplacian.h"

#include <algorithm>
#include <cmath>
#include <exception>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace facetune {

absl::StatusOr<UniformLaplacian> UniformLaplacian::Create(const Mesh& mesh) {
  try {
    return CreateOrThrow(mesh);
  } catch (const std::exception& e) {  // allocation failure
    return absl::ResourceExhaustedError(
        absl::StrCat("building the Laplacian: ", e.what()));
  }
}

absl::StatusOr<UniformLaplacian> UniformLaplacian::CreateOrThrow(
    const Mesh& mesh) {
  const int64_t v_count = mesh.num_vertices();
  std::vector<std::vector<int32_t>> adj(v_count);
  for (int64_t f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = mesh.triangles(f, k);
      const int32_t b = mesh.triangles(f, (k + 1) % 3);
      if (a < 0 || a >= v_count || b < 0 || b >= v_count || a == b) {
        return absl::InvalidArgumentError(
            absl::StrCat("face ", f, " has an index outside [0, ", v_count,
                         ") or a repeated corner"));
      }
      adj[a].push_back(b);
      adj[b].push_back(a);
    }
  }
  UniformLaplacian lap;
  lap.offsets_.reserve(v_count + 1);
  lap.offsets_.push_back(0);
  for (auto& n : adj) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
    lap.neighbors_.insert(lap.neighbors_.end(), n.begin(), n.end());
    lap.offsets_.push_back(static_cast<int32_t>(lap.neighbors_.size()));
  }
  return lap;
}

double UniformLaplacian::MeshLoss(const float* xyz) const {
  const int64_t v_count = num_vertices();
  double total = 0;
  for (int64_t i = 0; i < v_count; ++i) {
    const int32_t begin = offsets_[i];
    const int32_t end = offsets_[i + 1];
    double mean[3] = {0, 0, 0};
    for (int32_t k = begin; k < end; ++k) {
      for (int d = 0; d < 3; ++d) mean[d] += xyz[3 * neighbors_[k] + d];
    }
    const double inv = end > begin ? 1.0 / (end - begin) : 0.0;
    double sq = 0;
    for (int d = 0; d < 3; ++d) {
      const double e = mean[d] * inv - xyz[3 * i + d];
      sq += e * e;
    }
    total += std::sqrt(sq);
  }
  return v_count > 0 ? total / static_cast<double>(v_count) : 0.0;
}

absl::StatusOr<double> UniformLaplacian::LossFlat(
    absl::Span<const float> positions) const {
  const size_t per_mesh = static_cast<size_t>(num_vertices()) * 3;
  if (per_mesh == 0 || positions.empty() || positions.size() % per_mesh != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "positions hold ", positions.size(),
        " floats, expected a positive multiple of V * 3 = ", per_mesh));
  }
  const size_t batch = positions.size() / per_mesh;
  double sum = 0;
  for (size_t b = 0; b < batch; ++b) {
    sum += MeshLoss(positions.data() + b * per_mesh);
  }
  return sum / static_cast<double>(batch);
}

absl::StatusOr<double> UniformLaplacian::Loss(
    const std::vector<Positions>& batch) const {
  if (batch.empty()) return absl::InvalidArgumentError("empty batch");
  double sum = 0;
  for (size_t b = 0; b < batch.size(); ++b) {
    if (batch[b].rows() != num_vertices()) {
      return absl::InvalidArgumentError(
          absl::StrCat("batch mesh ", b, " has ", batch[b].rows(),
                       " vertices, expected ", num_vertices()));
    }
    sum += MeshLoss(batch[b].data());
  }
  return sum / static_cast<double>(batch.size());
}

SparseOp UniformLaplacian::AsSparseOp() const {
  SparseOp op;
  op.out = op.in = num_vertices();
  for (int64_t i = 0; i < num_vertices(); ++i) {
    const int32_t begin = offsets_[i];
    const int32_t end = offsets_[i + 1];
    const float w = end > begin ? 1.0f / static_cast<float>(end - begin) : 0;
    bool diagonal_done = false;
    auto add = [&](int64_t col, float value) {
      op.rows.push_back(i);
      op.cols.push_back(col);
      op.values.push_back(value);
    };
    for (int32_t k = begin; k < end; ++k) {
      if (!diagonal_done && neighbors_[k] > i) {
        add(i, -1.0f);
        diagonal_done = true;
      }
      add(neighbors_[k], w);
    }
    if (!diagonal_done) add(i, -1.0f);
  }
  return op;
}

}  // namespace facetune
