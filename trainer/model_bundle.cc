#include "trainer/model_bundle.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/serialize.h>

#include <mutex>
#include <sstream>
#include <utility>

#include "core/model/architecture.h"
#include "core/topology/serialize.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {

absl::StatusOr<TrainingTopology> BuildTrainingTopology(const Mesh& mesh,
                                                       int levels) {
  TrainingTopology t;
  t.options.levels = levels;
  ASSIGN_OR_RETURN(t.hierarchy, BuildHierarchy(mesh, t.options));
  ASSIGN_OR_RETURN(t.spirals, ComputeHierarchySpirals(t.hierarchy));
  ASSIGN_OR_RETURN(t.net, MakeNetTopology(t.hierarchy, t.spirals));
  return t;
}

BundleContents MakeBundle(Trainer& trainer, const TrainingTopology& topology,
                          const std::vector<std::string>& expressions,
                          const std::string& name, ClassCodes class_codes) {
  BundleContents b;
  b.name = name;
  b.version = 1;
  b.architecture =
      ArchitectureFrom(trainer.options().generator, topology.options);
  const TrainingData& d = trainer.data();
  b.template_mesh = d.template_mesh;
  b.hierarchy = SerializeHierarchy(topology.hierarchy);
  for (const Spirals& s : topology.spirals) {
    b.level_spirals.push_back(SerializeSpirals(s));
  }
  b.mean =
      Eigen::Map<const Positions>(d.mean.data_ptr<float>(), d.mean.size(0), 3);
  b.std =
      Eigen::Map<const Positions>(d.std.data_ptr<float>(), d.std.size(0), 3);
  b.expressions = expressions;
  b.neutral_expression = 0;
  b.class_styles =
      class_codes == ClassCodes::kMeans
          ? trainer.ClassStyles()
          : std::vector<std::vector<float>>(
                expressions.size(),
                std::vector<float>(trainer.options().generator.style_dim));
  std::ostringstream weights;
  torch::save(trainer.generator(), weights);
  b.generator_weights = weights.str();
  return b;
}

TransferFn FaceModelTransfer(std::shared_ptr<const FaceModel> model) {
  return [model = std::move(model)](
             const TransferInputs& in) -> absl::StatusOr<Positions> {
    ASSIGN_OR_RETURN(TransferResult out,
                     model->Transfer({{*in.content_neutral},
                                      StyleFromMesh{*in.style_face}}));
    if (out.faces.size() != 1) return absl::InternalError("expected one face");
    return std::move(out.faces.front());
  };
}

absl::StatusOr<TransferFn> TrainedTransfer(
    Trainer& trainer, const TrainingTopology& topology,
    const std::vector<std::string>& expressions, const std::string& name) {
  const BundleContents bundle =
      MakeBundle(trainer, topology, expressions, name, ClassCodes::kZeros);
  // FaceModel::Create initializes a Generator before loading its weights.
  at::Generator rng = at::detail::getDefaultCPUGenerator();
  at::Tensor rng_state;
  {
    std::lock_guard<std::mutex> lock(rng.mutex());
    rng_state = rng.get_state();
  }
  absl::StatusOr<std::shared_ptr<const FaceModel>> model =
      FaceModel::Create(bundle);
  {
    std::lock_guard<std::mutex> lock(rng.mutex());
    rng.set_state(rng_state);
  }
  if (!model.ok()) return model.status();
  return FaceModelTransfer(*std::move(model));
}

}  // namespace facetune::trainer
