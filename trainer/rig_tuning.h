// Rig tuning: fits a trained bundle's class style codes (and, optionally, its
// decoder) to GenerateRig's own objective on the training subjects.
//
// A class code from `train` is the mean of the style encoder's codes of that
// class's training samples. Those codes carry some of each sample's identity
// (the coupling of expression and morphology), which the mean averages away,
// and a mean of codes is not the code whose decoding is the mean shape. Rig
// tuning instead minimizes what eval-rig scores: for each training subject i
// with neutral n_i and class sample x_ik, the rig's shape
//   n_i + decode_change(content(n_i), S_k, style(n_i))
// (decode(content(n_i), S_k) for a generator without residual translation)
// against x_ik, as the mean distance over the vertices x_ik moves by more than
// `support_mm` (every vertex for the neutral class). The encoders stay as
// trained; with `decoder_lr` > 0 the decoder's parameters are tuned too
// (it also decodes Transfer's styles: keep them with `transfer_weight`, and
// measure Transfer after).
#ifndef FACETUNE_TRAINER_RIG_TUNING_H_
#define FACETUNE_TRAINER_RIG_TUNING_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/dataset.h"
#include "core/model/bundle.h"

namespace facetune::trainer {

struct RigTuningOptions {
  int64_t steps = 400;            // Adam updates
  int64_t subjects_per_step = 4;  // each step scores every class of these
  double codes_lr = 1e-2;         // Adam on the class codes; 0: kept
  double decoder_lr = 0;          // Adam on the decoder; 0: kept
  double support_mm = 0.1;        // the scored vertices of a shape, as eval-rig
  // Weight of a second term that keeps Transfer from a mesh: each subject
  // put in each class with the style code of another training subject's
  // sample of that class (the style encoder's), against its own sample.
  // 0: the rig alone (Transfer from a mesh then degrades: the decoder also
  // decodes the encoder's codes).
  double transfer_weight = 0;
  // Weight of a term that keeps Neutralize: each training sample taken to
  // the neutral class's code from its own codes, against the subject's
  // neutral. 0: none.
  double neutralize_weight = 0;
  // Every term also scores the vertices off a shape's support (which the
  // rig's class support keeps still, but Transfer does not) with this
  // weight. 0: the support alone.
  double still_weight = 0;
  uint64_t seed = 1;  // subject sampling
  int threads = 2;    // intra-op threads
};

struct RigTuningResult {
  std::vector<std::vector<float>> class_styles;  // [classes][style_dim]
  std::string generator_weights;  // torch::save'd; empty when not tuned
  // The loss over every training subject before and after tuning, mm: the
  // rig's, the transfer term's (each subject from the next one's samples)
  // and the neutralize term's (0 without the term).
  double before_mm = 0, after_mm = 0;
  double transfer_before_mm = 0, transfer_after_mm = 0;
  double neutralize_before_mm = 0, neutralize_after_mm = 0;
};

// Called every few steps with the step and its loss (mm).
using RigTuningLog = std::function<void(int64_t step, double loss_mm)>;

// Tunes `bundle` on the samples of `train_subjects` in `dataset` (its
// classes, the bundle's). FailedPrecondition when no training subject has a
// neutral (or, with the transfer term, fewer than two do);
// InvalidArgument on bad options; libtorch errors as Internal.
absl::StatusOr<RigTuningResult> TuneRig(const BundleContents& bundle,
                                        const Dataset& dataset,
                                        const std::vector<int>& train_subjects,
                                        const RigTuningOptions& options,
                                        const RigTuningLog& log = nullptr);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_RIG_TUNING_H_
