// The FaceTuneGAN paper's evaluation protocol: AVD and the errors built on it
// (Eqs. 1, 11-14), over held-out subjects of a Dataset.
//
// Every error is in millimetres. Methods under test are callbacks, so the
// same code scores the baselines (offset copy, deformation transfer) and the
// network. Thread-safety: functions are reentrant; callbacks are called from
// the calling thread only.
#ifndef FACETUNE_CORE_EVAL_METRICS_H_
#define FACETUNE_CORE_EVAL_METRICS_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/mesh/mesh.h"

namespace facetune {

// Eq. 1: average vertex distance, mean over vertices of ||a_v - b_v||, mm.
double Avd(const Positions& a, const Positions& b);
// Per-vertex distances ||a_v - b_v||, [V] float32, mm.
std::vector<float> VertexDistances(const Positions& a, const Positions& b);

// A transfer query of the protocol: put `expression` of `style_subject` onto
// `content_subject` (c != c'); the ground truth is x_{c, expression}.
struct Triplet {
  int content_subject = 0;  // c
  int style_subject = 0;    // c'
  int expression = 0;       // s, never neutral
};

// The inputs a transfer method sees, all [V, 3] float32 mm.
struct TransferInputs {
  const Positions* content_neutral;  // x_{c, neutral}
  const Positions* style_face;       // x_{c', s}
  const Positions* style_neutral;    // x_{c', neutral}
  int content_subject;               // for methods that cache per target
  int expression = -1;               // the class; for transfer by class name
};
using TransferFn =
    std::function<absl::StatusOr<Positions>(const TransferInputs& inputs)>;

struct TripletOptions {
  int per_expression = 50;  // triplets drawn for each non-neutral expression
  uint64_t seed = 2021;
};

// Random triplets over `subjects` (fixed seed): for each non-neutral class,
// `per_expression` draws of an ordered pair c != c' that both have the class
// and a neutral. Deterministic.
std::vector<Triplet> SampleTriplets(const Dataset& dataset,
                                    const std::vector<int>& subjects,
                                    const TripletOptions& options = {});

// Mean and per-expression errors of one method.
struct ErrorSummary {
  double overall = 0;                    // mean over all queries, mm
  std::map<int, double> per_expression;  // class index -> mean, mm
  std::map<int, int> count;              // class index -> queries
};

// The summary restricted to `classes` (e.g. expressions held out of
// training): overall is the query-weighted mean over them; classes without
// queries are skipped. Empty (overall 0, no classes) when none has queries.
ErrorSummary Restrict(const ErrorSummary& summary,
                      const std::vector<int>& classes);

// Eq. 14: E_transfer = mean over triplets of AVD(T(x_{c,n}, x_{c',s},
// x_{c',n}), x_{c,s}). With `still_part`, also where the error lies: the
// same mean with only the vertices that the true expression leaves still
// (moved less than kStillMm from the content's neutral) counted, each still
// divided by V; so E_transfer - still part = the error on moving vertices.
inline constexpr double kStillMm = 0.1;
absl::StatusOr<ErrorSummary> EvaluateTransfer(
    const Dataset& dataset, const std::vector<Triplet>& triplets,
    const TransferFn& transfer, ErrorSummary* still_part = nullptr);

// Eq. 11: E_rec = mean over samples of AVD(R(x), x), R a reconstruction.
using MeshFn =
    std::function<absl::StatusOr<Positions>(const FaceSample& sample)>;
absl::StatusOr<ErrorSummary> EvaluateReconstruction(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& reconstruct);

// Eq. 13: E_neu = mean over non-neutral samples of AVD(N(x_{c,s}), x_{c,n}),
// N a neutralizer.
absl::StatusOr<ErrorSummary> EvaluateNeutralization(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& neutralize);

// Eq. 12: identity decomposition. For each subject c, D(x_{c,s}) over all its
// samples s should be one face (the identity alone, e.g. content code decoded
// with the neutral style). With y_{c,s} = D(x_{c,s}) and mean face
// ybar_c = mean_s y_{c,s}, the standard deviation at vertex v is
//   sigma_{c,v} = sqrt( (1/S_c) sum_s ||y_{c,s,v} - ybar_{c,v}||^2 )
// (population sd of the 3D point, in mm), and
//   E_id_decomp = mean_c mean_v sigma_{c,v}.
absl::StatusOr<double> EvaluateIdentityDecomposition(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& decompose);

// Offset copy, the paper's "blendshape transfer" baseline:
//   x_{c,n} + x_{c',s} - x_{c',n}.
TransferFn OffsetCopy();

// The mean offset of each class over `train_subjects`, mean of x_{.,s} -
// x_{.,n}: [classes] of [V, 3] float32 mm (neutral's is zero).
// InvalidArgument when a non-neutral class has no training sample.
absl::StatusOr<std::vector<Positions>> ClassMeanOffsets(
    const Dataset& dataset, const std::vector<int>& train_subjects);

// The neutralization baseline: subtract the mean offset of the sample's class
// (ClassMeanOffsets over `train_subjects`). Needs the class label.
absl::StatusOr<MeshFn> ClassMeanOffsetNeutralizer(
    const Dataset& dataset, const std::vector<int>& train_subjects);

// The baseline with the inputs of transfer by class name (the target face
// and the class, no source face): x_{c,n} + the class's mean training offset
// (ClassMeanOffsets over `train_subjects`). Needs TransferInputs::expression.
absl::StatusOr<TransferFn> ClassMeanOffsetTransfer(
    const Dataset& dataset, const std::vector<int>& train_subjects);

}  // namespace facetune

#endif  // FACETUNE_CORE_EVAL_METRICS_H_
