#include "trainer/synth_command.h"

#include <chrono>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/figures.h"

namespace facetune::trainer {

namespace {

// The mean over triplets of the distance between `prediction` (c, c') of
// each triplet and the dataset's ground truth x_{c,s}.
ErrorSummary MeasureAgainstGroundTruth(
    const IctSynth& synth, const Dataset& dataset,
    const std::vector<Triplet>& triplets,
    const std::function<Positions(const SubjectParams&, const SubjectParams&,
                                  int)>& prediction) {
  ErrorSummary s;
  for (const Triplet& t : triplets) {
    const SubjectParams c = synth.DrawSubject(t.content_subject);
    const SubjectParams other = synth.DrawSubject(t.style_subject);
    const Positions best = prediction(c, other, t.expression);
    const int gt = dataset.Find(t.content_subject, t.expression);
    const double err = Avd(best, dataset.samples[gt].positions);
    s.per_expression[t.expression] += err;
    s.count[t.expression] += 1;
    s.overall += err;
  }
  for (auto& [e, sum] : s.per_expression) sum /= s.count[e];
  if (!triplets.empty()) s.overall /= static_cast<double>(triplets.size());
  return s;
}

}  // namespace

ErrorSummary MeasureStyleFloor(const IctSynth& synth, const Dataset& dataset,
                               const std::vector<Triplet>& triplets) {
  return MeasureAgainstGroundTruth(
      synth, dataset, triplets,
      [&](const SubjectParams& c, const SubjectParams& other, int e) {
        return synth.Expression(c, other, e);
      });
}

ErrorSummary MeasureNoiseFloor(const IctSynth& synth, const Dataset& dataset,
                               const std::vector<Triplet>& triplets) {
  return MeasureAgainstGroundTruth(
      synth, dataset, triplets,
      [&](const SubjectParams& c, const SubjectParams&, int e) {
        return synth.Expression(c, c, e);
      });
}

absl::Status RunSynth(const SynthCommandOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  SynthOptions synth_options = options.synth;
  ASSIGN_OR_RETURN(synth_options.law, ParseCouplingLaw(options.law));
  ASSIGN_OR_RETURN(synth_options.expressions,
                   ParseExpressionSet(options.expressions));
  ASSIGN_OR_RETURN(IctModel model,
                   LoadIctModel(options.ict_dir, options.synth.threads));
  ASSIGN_OR_RETURN(const IctSynth synth,
                   IctSynth::Create(std::move(model), synth_options));
  ASSIGN_OR_RETURN(const Dataset ds,
                   GenerateIctCoupled(synth, options.out_dir));
  const double gen_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  std::cout << absl::StrFormat(
      "generated %d subjects x %d expressions in %s (%.1f s, %d threads)\n",
      options.synth.subjects, static_cast<int>(ds.expressions.size()),
      options.out_dir, gen_s, options.synth.threads);

  const HeldOut held_out = SampleHeldOut(ds, options.split);
  const Split& split = held_out.split;
  const std::vector<Triplet>& triplets = held_out.triplets;
  ASSIGN_OR_RETURN(const ErrorSummary offset,
                   EvaluateTransfer(ds, triplets, OffsetCopy()));
  const ErrorSummary floor = MeasureStyleFloor(synth, ds, triplets);
  const double ratio = floor.overall > 0 ? offset.overall / floor.overall : 0;
  std::cout << absl::StrFormat(
      "held-out: %d subjects, %d triplets\n"
      "offset copy E_transfer %.4f mm, style floor %.4f mm, ratio %.2fx\n",
      static_cast<int>(split.test_subjects.size()),
      static_cast<int>(triplets.size()), offset.overall, floor.overall, ratio);
  const bool noisy = synth_options.noise_mm > 0;
  const ErrorSummary noise =
      noisy ? MeasureNoiseFloor(synth, ds, triplets) : ErrorSummary{};
  if (noisy) {
    std::cout << absl::StrFormat(
        "noise alone (clean vs noisy ground truth) %.4f mm\n", noise.overall);
  }

  nlohmann::json j;
  j["generation_seconds"] = gen_s;
  j["threads"] = options.synth.threads;
  j["test_subjects"] = split.test_subjects.size();
  j["split_seed"] = options.split.split_seed;
  j["test_fraction"] = options.split.test_fraction;
  j["triplets"] = triplets.size();
  j["triplet_seed"] = options.split.triplets.seed;
  j["offset_copy_e_transfer_mm"] = offset.overall;
  j["style_floor_mm"] = floor.overall;
  j["ratio"] = ratio;
  j["law"] = options.law;
  j["expressions"] = options.expressions;
  j["identity_sigma"] = synth_options.identity_sigma;
  j["seed"] = synth_options.seed;
  j["noise_mm"] = synth_options.noise_mm;
  if (noisy) j["noise_floor_mm"] = noise.overall;
  for (const auto& [e, v] : offset.per_expression) {
    nlohmann::json& row = j["per_expression"][ds.expressions[e]];
    row = {{"offset_copy_mm", v},
           {"style_floor_mm", floor.per_expression.at(e)}};
    if (noisy) row["noise_floor_mm"] = noise.per_expression.at(e);
  }
  RETURN_IF_ERROR(
      WriteFileAtomically(options.out_dir + "/benchmark.json", j.dump(1)));
  if (!options.contact_sheet.empty()) {
    const int subject =
        split.test_subjects.empty() ? 0 : split.test_subjects[0];
    RETURN_IF_ERROR(
        WriteExpressionContactSheet(ds, subject, options.contact_sheet));
    std::cout << "contact sheet: " << options.contact_sheet << "\n";
  }
  return absl::OkStatus();
}

}  // namespace facetune::trainer
