// A trained generator as a model bundle, built in memory the way
// `facetune-train train` writes model.ftb, and its evaluation through
// FaceModel, the code the server runs on that bundle.
#ifndef FACETUNE_TRAINER_MODEL_BUNDLE_H_
#define FACETUNE_TRAINER_MODEL_BUNDLE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/eval/metrics.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/nn/facetune_gan.h"
#include "core/topology/hierarchy.h"
#include "core/topology/spiral.h"
#include "trainer/training.h"

namespace facetune::trainer {

// The mesh hierarchy and spirals the networks are built on: the network
// operators, and what the bundle stores to rebuild them.
struct TrainingTopology {
  HierarchyOptions options;
  MeshHierarchy hierarchy;
  std::vector<Spirals> spirals;  // [levels + 1], the template's first
  std::shared_ptr<const NetTopology> net;
};

// The hierarchy of `levels` coarser levels below `mesh` (the default
// factor) and its spirals (the default length and dilation).
absl::StatusOr<TrainingTopology> BuildTrainingTopology(const Mesh& mesh,
                                                       int levels);

// What a bundle's class codes are: each class's mean style code
// (Trainer::ClassStyles, the released bundle's), or zeros, for a bundle that
// only transfers from meshes (the evaluations during training, which need
// not encode every class's samples).
enum class ClassCodes { kMeans, kZeros };

// The bundle of `trainer`'s current generator, built on `topology`, with
// the dataset's class names `expressions` (the first is neutral), its class
// codes and the weights. training_config_json and evaluation_json are left
// empty.
BundleContents MakeBundle(Trainer& trainer, const TrainingTopology& topology,
                          const std::vector<std::string>& expressions,
                          const std::string& name,
                          ClassCodes class_codes = ClassCodes::kMeans);

// A transfer callback for EvaluateTransfer: `model`'s Transfer of the
// content neutral to the style face (StyleFromMesh), as the server runs it.
TransferFn FaceModelTransfer(std::shared_ptr<const FaceModel> model);

// FaceModelTransfer of the model of MakeBundle(trainer, ..., kZeros).
// Building the model leaves libtorch's random generator as it was, so that
// evaluating during training does not change what training draws.
absl::StatusOr<TransferFn> TrainedTransfer(
    Trainer& trainer, const TrainingTopology& topology,
    const std::vector<std::string>& expressions, const std::string& name);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_MODEL_BUNDLE_H_
