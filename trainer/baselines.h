// Baseline transfer methods as evaluation callbacks, shared by the
// eval-baselines and eval commands.
#ifndef FACETUNE_TRAINER_BASELINES_H_
#define FACETUNE_TRAINER_BASELINES_H_

#include "core/data/dataset.h"
#include "core/eval/metrics.h"

namespace facetune::trainer {

// Deformation transfer (Sumner & Popovic 2004) on the dataset's triangles,
// with one prefactored solver per content subject, cached in the returned
// function. `dataset` must outlive it. Not thread-safe.
TransferFn DeformationTransferFn(const Dataset& dataset);

// The report name of core/eval's ClassMeanOffsetTransfer: the target face
// plus the class's mean training offset, the baseline with the inputs of
// transfer by class name.
inline constexpr char kClassMeanOffsetTransfer[] =
    "class-mean offset (target + the class's mean training offset)";

// What each kind of method is given besides the target's neutral face
// (MethodReport::inputs).
inline constexpr char kInputsMeshAlone[] = "the source's expression mesh alone";
inline constexpr char kInputsMeshAndNeutral[] =
    "the source's expression mesh and the source's neutral mesh";
inline constexpr char kInputsClassName[] = "the class name (no source face)";
inline constexpr char kInputsClassAndTraining[] =
    "the class name and the training subjects' offsets of that class";

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_BASELINES_H_
