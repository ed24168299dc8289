#include "core/model/generator_loading.h"

#include <torch/serialize.h>

#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_join.h"
#include "core/model/architecture.h"
#include "core/topology/serialize.h"
#include "core/util/status_macros.h"

namespace facetune::internal {
namespace {

// Name -> shape of every parameter and buffer of `m`.
std::vector<std::pair<std::string, std::vector<int64_t>>> Shapes(
    const torch::nn::Module& m) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  for (const auto& p : m.named_parameters()) {
    out.emplace_back(p.key(), p.value().sizes().vec());
  }
  for (const auto& p : m.named_buffers()) {
    out.emplace_back(p.key(), p.value().sizes().vec());
  }
  return out;
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  return absl::StrCat("[", absl::StrJoin(shape, ", "), "]");
}

}  // namespace

absl::StatusOr<std::shared_ptr<const NetTopology>> LoadTopology(
    const BundleContents& b) {
  const BundleArchitecture& a = b.architecture;
  absl::StatusOr<MeshHierarchy> h = DeserializeHierarchy(b.hierarchy);
  if (!h.ok()) {
    return absl::Status(h.status().code(), absl::StrCat("bundle hierarchy: ",
                                                        h.status().message()));
  }
  if (h->input.num_vertices() != b.template_mesh.num_vertices() ||
      h->input.triangles != b.template_mesh.triangles) {
    return absl::InvalidArgumentError(absl::StrCat(
        "bundle hierarchy is built on a mesh of ", h->input.num_vertices(),
        " vertices and ", h->input.num_faces(),
        " faces, not on the bundle's template (",
        b.template_mesh.num_vertices(), " vertices, ",
        b.template_mesh.num_faces(), " faces)"));
  }
  if (static_cast<int64_t>(h->levels.size()) != a.hierarchy_levels ||
      h->factor != a.hierarchy_factor) {
    return absl::InvalidArgumentError(
        absl::StrCat("bundle hierarchy has ", h->levels.size(),
                     " levels (factor ", h->factor, "), the architecture says ",
                     a.hierarchy_levels, " (factor ", a.hierarchy_factor, ")"));
  }
  std::vector<Spirals> spirals;
  for (size_t l = 0; l < b.level_spirals.size(); ++l) {
    absl::StatusOr<Spirals> s = DeserializeSpirals(b.level_spirals[l]);
    if (!s.ok()) {
      return absl::Status(s.status().code(),
                          absl::StrCat("bundle spirals of level ", l, ": ",
                                       s.status().message()));
    }
    if (s->length != a.spiral_length || s->dilation != a.spiral_dilation) {
      return absl::InvalidArgumentError(absl::StrCat(
          "bundle spirals of level ", l, " have length ", s->length,
          " (dilation ", s->dilation, "), the architecture says ",
          a.spiral_length, " (", a.spiral_dilation, ")"));
    }
    spirals.push_back(*std::move(s));
  }
  return MakeNetTopology(*h, spirals);
}

// torch::load swaps each tensor's storage for the archive's without
// changing its dtype, so a float16 tensor must be float16 in the module
// before loading: the bundle's float16_tensors are made so first, and
// turned back into float32 after. A tensor whose storage is then too small
// for its elements was stored in another precision than the bundle says.
absl::Status SetFloat16(Generator& g, const std::vector<std::string>& names,
                        bool half) {
  torch::NoGradGuard no_grad;
  auto params = g->named_parameters(/*recurse=*/true);
  auto buffers = g->named_buffers(/*recurse=*/true);
  for (const std::string& name : names) {
    at::Tensor* t = params.find(name);
    if (t == nullptr) t = buffers.find(name);
    if (t == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(
          "bundle float16 tensor ", name, " is not in the generator"));
    }
    t->set_data(t->to(half ? at::kHalf : at::kFloat));
  }
  return absl::OkStatus();
}

absl::Status CheckStorage(Generator& g) {
  std::vector<std::pair<std::string, at::Tensor>> all;
  for (const auto& p : g->named_parameters(/*recurse=*/true)) {
    all.emplace_back(p.key(), p.value());
  }
  for (const auto& b : g->named_buffers(/*recurse=*/true)) {
    all.emplace_back(b.key(), b.value());
  }
  for (const auto& [name, t] : all) {
    if (t.storage().nbytes() <
        static_cast<size_t>(t.storage_offset() + t.numel()) *
            t.element_size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("bundle generator weights: ", name,
                       " is stored in another precision than the bundle's "
                       "float16_tensors say"));
    }
  }
  return absl::OkStatus();
}

// Builds the Generator of the bundle's architecture and loads its weights.
// torch::load replaces each tensor by the archive's (Tensor::set_) without
// comparing shapes, so the shapes are compared here.
absl::StatusOr<Generator> LoadGenerator(
    const BundleContents& bundle, std::shared_ptr<const NetTopology> topology) {
  return Guarded(
      absl::StatusCode::kInvalidArgument, "bundle generator weights",
      [&]() -> absl::StatusOr<Generator> {
        Generator g(std::move(topology),
                    GeneratorOptionsFrom(bundle.architecture));
        const auto expected = Shapes(*g);
        RETURN_IF_ERROR(SetFloat16(g, bundle.float16_tensors, true));
        std::istringstream in(bundle.generator_weights);
        torch::load(g, in);
        RETURN_IF_ERROR(CheckStorage(g));
        RETURN_IF_ERROR(SetFloat16(g, bundle.float16_tensors, false));
        const auto loaded = Shapes(*g);
        for (size_t i = 0; i < expected.size(); ++i) {
          if (loaded[i] != expected[i]) {
            return absl::InvalidArgumentError(absl::StrCat(
                "bundle generator weights do not match the architecture: ",
                expected[i].first, " is ", ShapeString(loaded[i].second),
                " in the weights, the architecture needs ",
                ShapeString(expected[i].second)));
          }
        }
        g->eval();
        return g;
      });
}

}  // namespace facetune::internal
