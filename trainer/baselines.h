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

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_BASELINES_H_
