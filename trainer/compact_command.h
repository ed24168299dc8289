// `facetune-train compact`: a bundle made compact for shipping (float16 for
// the generator's large tensors, core/model/weight_precision.h), written
// only when its outputs stay within --max-change-mm of the original's: every
// tensor of at least min_elements when that fits, else the tensors that move
// the outputs least, added one at a time while the whole set fits.
//
// The change is measured on Transfer: every face scored (the dataset's test
// subjects when --data is given, at most max_faces of them; else the
// template) is given every class's style and, in turn, the style of each
// other scored face; the largest vertex distance between the two bundles'
// outputs is the figure compared with max_change_mm. The large tensors left
// in float32 may then be rounded to fewer mantissa bits (the whole change,
// float16 and rounding, is measured again against the limit), and the
// bundle written compressed (lossless).
#ifndef FACETUNE_TRAINER_COMPACT_COMMAND_H_
#define FACETUNE_TRAINER_COMPACT_COMMAND_H_

#include <cstdint>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "core/model/weight_precision.h"

namespace facetune::trainer {

struct CompactCommandOptions {
  std::string model_path;  // the bundle to compact
  std::string out_path;    // the compact bundle
  std::string data_dir;    // optional: faces of its test subjects
  double max_change_mm = 0.01;
  int64_t min_elements = kHalfPrecisionMinElements;
  int max_faces = 32;
  // The large tensors left float32 rounded to this many mantissa bits
  // (WithRoundedFloat32Tensors; 23: unchanged), counted in the change.
  int float32_mantissa_bits = 23;
  bool compress = false;  // write format version 3 (BundleContents::compressed)
  // The compact bundle's model name (BundleContents::name); unset: the
  // input's. A shipped bundle takes its directory's name under models/.
  std::optional<std::string> name;
  int threads = 2;
};

absl::Status RunCompact(const CompactCommandOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_COMPACT_COMMAND_H_
