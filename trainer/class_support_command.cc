#include "trainer/class_support_command.h"

#include <iostream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/dataset.h"
#include "core/model/bundle.h"
#include "core/util/status_macros.h"
#include "trainer/eval_split.h"

namespace facetune::trainer {

absl::Status RunClassSupport(const ClassSupportCommandOptions& options) {
  ASSIGN_OR_RETURN(BundleTrainingSet t,
                   LoadBundleTrainingSet(options.model_path, options.data_dir,
                                         options.threads));
  BundleContents& bundle = t.bundle;
  const Dataset& ds = t.dataset;
  bundle.class_support = ClassSupportWeights(ds, t.train_subjects);
  if (bundle.class_support.empty()) {
    return absl::FailedPreconditionError(
        "the training subjects have no neutral samples");
  }
  RETURN_IF_ERROR(WriteBundle(options.out_path, bundle));
  int64_t kept = 0;
  for (uint8_t w : bundle.class_support) kept += w > 0;
  std::cout << absl::StrFormat(
      "class support of %d classes from %d training subjects: %.1f%% of "
      "class x vertex weights above 0; wrote %s\n",
      static_cast<int>(ds.expressions.size()),
      static_cast<int>(t.train_subjects.size()),
      100.0 * kept / bundle.class_support.size(), options.out_path);
  return absl::OkStatus();
}

}  // namespace facetune::trainer
