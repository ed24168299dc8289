#include "trainer/tune_rig_command.h"

#include <iostream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/model/bundle.h"
#include "core/util/status_macros.h"
#include "trainer/eval_split.h"

namespace facetune::trainer {

absl::Status RunTuneRig(const TuneRigCommandOptions& options) {
  ASSIGN_OR_RETURN(BundleTrainingSet t,
                   LoadBundleTrainingSet(options.model_path, options.data_dir,
                                         options.tuning.threads));
  BundleContents& bundle = t.bundle;
  ASSIGN_OR_RETURN(RigTuningResult tuned,
                   TuneRig(bundle, t.dataset, t.train_subjects, options.tuning,
                           [](int64_t step, double loss_mm) {
                             std::cout << absl::StrFormat(
                                              "step %d  rig loss %.4f mm\n",
                                              static_cast<int>(step), loss_mm)
                                       << std::flush;
                           }));
  const char* tuned_what =
      tuned.generator_weights.empty() ? "class codes" : "codes and decoder";
  bundle.class_styles = std::move(tuned.class_styles);
  if (!tuned.generator_weights.empty()) {
    bundle.generator_weights = std::move(tuned.generator_weights);
  }
  RETURN_IF_ERROR(WriteBundle(options.out_path, bundle));
  if (options.tuning.transfer_weight > 0) {
    std::cout << absl::StrFormat(
        "transfer term (each subject from the next one's samples): %.4f -> "
        "%.4f mm\n",
        tuned.transfer_before_mm, tuned.transfer_after_mm);
  }
  if (options.tuning.neutralize_weight > 0) {
    std::cout << absl::StrFormat("neutralize term: %.4f -> %.4f mm\n",
                                 tuned.neutralize_before_mm,
                                 tuned.neutralize_after_mm);
  }
  std::cout << absl::StrFormat(
      "rig loss on %d training subjects: %.4f -> %.4f mm (%s); wrote %s\n",
      static_cast<int>(t.train_subjects.size()), tuned.before_mm,
      tuned.after_mm, tuned_what, options.out_path);
  return absl::OkStatus();
}

}  // namespace facetune::trainer
