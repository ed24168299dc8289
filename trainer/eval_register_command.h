// `facetune-train eval-register`: the any-topology benchmark
// (docs/registration.md "Evaluation"). Held-out faces of an ICT shape set,
// each with smooth random detail beyond the identity model, are rebuilt as
// users hold heads (core/data/user_head_benchmark.h: remeshed to several
// vertex counts, cropped, with a back of the head and eyeballs, shuffled,
// in metres and turned), registered (core/data/face_registration.h), and
// scored:
//   - registration: each template vertex against its known position on the
//     user's surface, in the user's frame (mm), mean and 95th percentile,
//     with the time of each stage;
//   - rig: the bundle's rig on the registered face carried to the head
//     (core/data/user_mesh.h), each shape on its support, against the
//     generator's ground truth carried exactly; next to the same model on
//     the original topology, and ICT's shapes offset-copied and
//     deformation-transferred through the same correspondence.
// Writes report.md and report.json.
#ifndef FACETUNE_TRAINER_EVAL_REGISTER_COMMAND_H_
#define FACETUNE_TRAINER_EVAL_REGISTER_COMMAND_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "core/data/face_registration.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct EvalRegisterOptions {
  std::string model_path;  // model.ftb trained on the ICT shape set
  std::string data_dir;    // the dataset with its metadata.json
  std::string ict_dir;     // ICT-FaceKit (../shared/data/ict-face)
  std::string report_dir;  // created if missing
  SplitPart part = SplitPart::kTest;
  int subjects = 4;        // the first ones of the part
  double detail_mm = 1.5;  // smooth off-span detail, largest displacement
  // Give the registration the head's true positions of ICT's 68 landmarks
  // (as `facetune register --landmarks`), instead of its automatic
  // alignment.
  bool landmarks = false;
  // The registration's options (its prior, normal detail and NICP); the
  // landmarks are set per head when `landmarks`.
  RegistrationOptions registration;
  // The head's parts beyond the remeshed face (core/data's
  // UserHeadOptions): forehead crop, back of the head, eyeballs.
  double crop_mm = 12.0;
  bool back_of_head = true;
  bool eyeballs = true;
  // Indices into the benchmark's head variants (empty: all; see --help).
  std::vector<int> variants;
  int threads = 2;
  std::string command_line;  // recorded in the report
};

// The head variants, in report order ("template triangulation", ...).
std::vector<std::string> RegisterBenchmarkVariants();

absl::Status RunEvalRegister(const EvalRegisterOptions& options);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_EVAL_REGISTER_COMMAND_H_
