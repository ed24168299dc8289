// facetune-train: datasets, training and evaluation.
//
//   facetune-train synth --out DIR [...]             the ict-coupled benchmark
//   facetune-train eval-baselines --data DIR --report OUT
//   facetune-train train --data DIR --out DIR [--preset smoke|quick|default]
//   facetune-train eval --model model.ftb --data DIR --report OUT
//   facetune-train eval-rig --model model.ftb --data DIR --report OUT
//   facetune-train eval-register --model model.ftb --data DIR --report OUT
//   facetune-train class-support --model IN.ftb --data DIR --out OUT.ftb
//   facetune-train tune-rig --model IN.ftb --data DIR --out OUT.ftb
#include <ATen/Parallel.h>
#include <malloc.h>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_join.h"
#include "core/mesh/mesh_io.h"
#include "trainer/class_support_command.h"
#include "trainer/cli_flags.h"
#include "trainer/compact_command.h"
#include "trainer/eval_baselines_command.h"
#include "trainer/eval_command.h"
#include "trainer/eval_register_command.h"
#include "trainer/eval_rig_command.h"
#include "trainer/eval_stream_command.h"
#include "trainer/synth_command.h"
#include "trainer/train_command.h"

namespace facetune::trainer {
namespace {

CLI::App* AddSynth(CLI::App& app, SynthCommandOptions* synth) {
  CLI::App* cmd = app.add_subcommand(
      "synth",
      "Generate the ict-coupled benchmark (FaceScape layout + metadata.json) "
      "and measure offset copy against the style error floor");
  cmd->add_option("--out", synth->out_dir, "Output dataset directory")
      ->required();
  cmd->add_option("--ict", synth->ict_dir,
                  "ICT-FaceKit data directory (env FACETUNE_DATA_DIR)")
      ->capture_default_str();
  cmd->add_option("--subjects", synth->synth.subjects, "Number of subjects")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--seed", synth->synth.seed, "Random seed")
      ->capture_default_str();
  cmd->add_option("--sigma", synth->synth.identity_sigma,
                  "Identity coefficient sd (in mode sds)")
      ->capture_default_str();
  cmd->add_option("--scale-gain", synth->synth.scale_gain,
                  "Amplification of local size differences")
      ->capture_default_str();
  cmd->add_option("--scale-exponent", synth->synth.scale_exponent,
                  "Exponent of the size law")
      ->capture_default_str();
  cmd->add_option("--rotation-gain", synth->synth.rotation_gain,
                  "Amplification of normal rotation")
      ->capture_default_str();
  cmd->add_option("--pivot-shift", synth->synth.pivot_shift_mm,
                  "sd of the identity-specific jaw pivot shift, mm")
      ->capture_default_str();
  cmd->add_option("--intensity-sigma", synth->synth.intensity_sigma,
                  "Log-normal sd of per-subject expression intensity")
      ->capture_default_str();
  cmd->add_option("--asymmetry-sigma", synth->synth.asymmetry_sigma,
                  "sd of per-subject left/right asymmetry")
      ->capture_default_str();
  cmd->add_option("--law", synth->law,
                  "Coupling of expression and morphology (docs/dataset.md)")
      ->check(CLI::IsMember({"ict-coupled", "ict-coupled-b"}))
      ->capture_default_str();
  cmd->add_option("--expressions", synth->expressions,
                  "Expression set: FaceScape's 20 classes, or every ICT "
                  "blendshape alone (54 classes with neutral: an ARKit-style "
                  "rig's shapes)")
      ->check(CLI::IsMember({"facescape", "ict"}))
      ->capture_default_str();
  cmd->add_option("--noise-mm", synth->synth.noise_mm,
                  "Scan-like noise on every mesh: sd M of the per-coordinate "
                  "part (plus a 30 mm-wave field of sd 2M); absent: clean, "
                  "--noise-mm alone: 0.1")
      ->expected(0, 1)
      ->default_str("0.1")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--threads", synth->synth.threads, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_option("--test-fraction", synth->split.test_fraction,
                  "Held-out subject fraction for the measurement")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--split-seed", synth->split.split_seed, "Split seed")
      ->capture_default_str();
  cmd->add_option("--triplets", synth->split.triplets.per_expression,
                  "Transfer triplets per expression")
      ->capture_default_str();
  cmd->add_option("--contact-sheet", synth->contact_sheet,
                  "Write a PNG contact sheet of one held-out subject");

  return cmd;
}

// --split test|val: the part of the split a command scores.
CLI::App* AddEvalBaselines(CLI::App& app, EvalBaselinesOptions* eval,
                           bool* no_dt) {
  CLI::App* cmd = app.add_subcommand(
      "eval-baselines",
      "Score offset copy, deformation transfer and the class-mean neutralizer "
      "on held-out subjects; write report.md, report.json, error_maps.png");
  cmd->add_option("--data", eval->data_dir, "Dataset (FaceScape layout)")
      ->required();
  cmd->add_option("--report", eval->report_dir, "Report directory")->required();
  cmd->add_option("--test-fraction", eval->split.test_fraction,
                  "Test subject fraction")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--val-fraction", eval->split.val_fraction,
                  "Validation subject fraction (drawn after the test "
                  "subjects; not in the class-mean offsets)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--split-seed", eval->split.split_seed, "Split seed")
      ->capture_default_str();
  AddSplitPart(cmd, &eval->part);
  cmd->add_option("--triplets", eval->split.triplets.per_expression,
                  "Transfer triplets per expression")
      ->capture_default_str();
  cmd->add_option("--threads", eval->threads, "Reader threads")
      ->capture_default_str();
  cmd->add_option("--error-maps", eval->error_map_rows,
                  "Triplets drawn in error_maps.png")
      ->capture_default_str();
  cmd->add_flag("--no-deformation-transfer", *no_dt,
                "Skip deformation transfer (slower baseline)");

  return cmd;
}

// The flags that override a preset's fields.
void AddOverrides(CLI::App* cmd, TrainOverrides* o) {
  cmd->add_option("--steps", o->steps,
                  "Generator updates (overrides the preset)");
  cmd->add_option("--batch", o->batch, "Batch size (overrides the preset)");
  cmd->add_option("--lr", o->lr, "Adam learning rate (overrides the preset)");
  cmd->add_option("--content-dim", o->content_dim,
                  "Content code length (overrides the preset)");
  cmd->add_option("--style-dim", o->style_dim,
                  "Style code length (overrides the preset)");
  cmd->add_option_function<int>(
         "--linear-path", [o](int v) { o->linear_path = v != 0; },
         "1: PCA-initialized linear paths beside the spiral "
         "networks, 0: the paper's network (overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  cmd->add_option_function<int>(
         "--identity-frames", [o](int v) { o->identity_frames = v != 0; },
         "1: per-vertex 3x3 frames, linear in the content code, "
         "applied to the linear expression offsets (needs the "
         "linear path; overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  cmd->add_option_function<int>(
         "--residual", [o](int v) { o->residual = v != 0; },
         "1: residual translation, x + G(c, s) - G(c, s_x), in "
         "the paired loss, evaluation and the served bundle; "
         "0: G(c, s) (overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  cmd->add_option("--pair-weight", o->pair_weight,
                  "Weight of the paired transfer loss, 0 = the paper's "
                  "unpaired objective (overrides the preset)");
  cmd->add_option_function<std::string>(
         "--expression-basis",
         [o](const std::string& v) {
           o->class_expression_basis = v == "classes";
         },
         "The linear path's expression basis: pca (global modes "
         "of the offsets) or classes (the classes' mean offsets "
         "first, then PCA of the rest) (overrides the preset)")
      ->check(CLI::IsMember({"pca", "classes"}));
  cmd->add_option("--laplacian-weight", o->laplacian_weight,
                  "Weight of the Laplacian smoothing term, mm "
                  "(overrides the preset)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option_function<std::string>(
         "--laplacian-target",
         [o](const std::string& v) { o->laplacian_of_change = v == "change"; },
         "What the Laplacian term smooths: mesh (the "
         "translated mesh, the paper) or change (its "
         "displacement from the content face) (overrides the "
         "preset)")
      ->check(CLI::IsMember({"mesh", "change"}));
  cmd->add_option("--pair-class-balance", o->pair_class_balance,
                  "Exponent p of the paired loss's class balance: a "
                  "sample's term weighted by (m_k / m)^-p, m_k its "
                  "class's mean offset from neutral; 0 = unweighted "
                  "(overrides the preset)")
      ->check(CLI::Range(0.0, 4.0));
  cmd->add_option("--adv-weight", o->adv_weight,
                  "Weight of the adversarial loss (overrides the preset)");
  cmd->add_option("--feat-weight", o->feat_weight,
                  "Weight of the feature-matching loss (overrides the preset)");
  cmd->add_option("--lr-final", o->lr_final_fraction,
                  "Cosine-decay the learning rate to this fraction of "
                  "--lr (1 = constant; overrides the preset)");
}

CLI::App* AddTrain(CLI::App& app, TrainCommandOptions* train) {
  CLI::App* cmd = app.add_subcommand(
      "train",
      "Train FaceTuneGAN on a dataset (FaceScape layout); writes model.ftb, "
      "report.md/json, train.csv and checkpoint.pt to --out");
  cmd->add_option("--data", train->data_dir, "Dataset directory")->required();
  cmd->add_option("--out", train->out_dir, "Output directory")->required();
  cmd->add_option("--preset", train->preset,
                  "smoke (CI), quick, default (ours, docs/training.md), paper "
                  "(the paper as is)")
      ->check(CLI::IsMember({"smoke", "quick", "default", "paper"}))
      ->capture_default_str();
  AddOverrides(cmd, &train->overrides);
  cmd->add_option("--seed", train->seed, "Random seed")->capture_default_str();
  cmd->add_option(
         "--threads", train->threads,
         "libtorch intra-op threads (libtorch sees 1 core here otherwise)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_flag("--resume", train->resume,
                "Continue from <out>/checkpoint.pt (from step 0 without one)");
  cmd->add_option("--checkpoint-every", train->checkpoint_every,
                  "Steps between checkpoints (0: a tenth of the run, at least "
                  "50); one is also written at the end")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--device", train->device, "cpu (cuda needs a CUDA libtorch)")
      ->capture_default_str();
  cmd->add_option("--test-fraction", train->split.test_fraction,
                  "Test subject fraction (never trained on nor evaluated "
                  "during training; stored in the bundle)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--val-fraction", train->split.val_fraction,
                  "Validation subject fraction (what training evaluates; "
                  "drawn after the test subjects)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--split-seed", train->split.split_seed, "Split seed")
      ->capture_default_str();
  cmd->add_option("--eval-triplets", train->split.triplets.per_expression,
                  "Final evaluation triplets per expression (validation)")
      ->capture_default_str();
  cmd->add_option("--name", train->model_name, "Model name in the bundle")
      ->capture_default_str();
  cmd->add_option("--holdout-expressions", train->holdout_expressions,
                  "Comma-separated expression classes left out of training; "
                  "their transfer (unseen styles) is reported separately")
      ->delimiter(',');

  return cmd;
}

CLI::App* AddEval(CLI::App& app, EvalCommandOptions* eval, bool* no_dt) {
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Score a model bundle on a dataset of its topology (E_transfer, E_rec, "
      "E_neu, E_id_decomp) next to offset copy and deformation transfer; write "
      "report.md/json and "
      "error_maps.png");
  cmd->add_option("--model", eval->model_path, "Model bundle (model.ftb)")
      ->required();
  cmd->add_option("--data", eval->data_dir, "Dataset (FaceScape layout)")
      ->required();
  cmd->add_option("--report", eval->report_dir, "Report directory")->required();
  cmd->add_option("--test-fraction", eval->split.test_fraction,
                  "Test subject fraction (default: the bundle's stored one; "
                  "on its training data only that one is accepted)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--val-fraction", eval->split.val_fraction,
                  "Validation subject fraction (default: the bundle's)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--split-seed", eval->split.split_seed,
                  "Split seed (default: the bundle's)");
  AddSplitPart(cmd, &eval->part);
  cmd->add_option("--triplets", eval->split.triplets.per_expression,
                  "Transfer triplets per expression")
      ->capture_default_str();
  cmd->add_option("--threads", eval->threads, "Threads")->capture_default_str();
  cmd->add_option("--support-mm", eval->support_mm,
                  "Also score the transfer of the source's change keeping its "
                  "support with this threshold (mm; 0: skip)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--no-deformation-transfer", *no_dt,
                "Skip the deformation-transfer baseline (slower)");

  return cmd;
}

CLI::App* AddClassSupport(CLI::App& app, ClassSupportCommandOptions* o) {
  CLI::App* cmd = app.add_subcommand(
      "class-support",
      "Add GenerateRig's class support (where each class moves the face in "
      "training) to a bundle trained without it, from its stored split's "
      "training subjects");
  cmd->add_option("--model", o->model_path, "Model bundle (.ftb)")->required();
  cmd->add_option("--data", o->data_dir, "The dataset it was trained on")
      ->required();
  cmd->add_option("--out", o->out_path, "The bundle to write")->required();
  cmd->add_option("--threads", o->threads, "Reader threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return cmd;
}

CLI::App* AddCompact(CLI::App& app, CompactCommandOptions* o) {
  CLI::App* cmd = app.add_subcommand(
      "compact",
      "Write a bundle with the generator's large tensors in float16 (about "
      "half the bytes), only if its Transfer outputs stay within "
      "--max-change-mm of the original's");
  cmd->add_option("--model", o->model_path, "Model bundle (model.ftb)")
      ->required();
  cmd->add_option("--out", o->out_path, "Compact bundle to write")->required();
  cmd->add_option("--data", o->data_dir,
                  "Dataset whose test subjects the change is measured on "
                  "(default: the template alone)");
  cmd->add_option("--max-change-mm", o->max_change_mm,
                  "Largest output change allowed (mm)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--min-elements", o->min_elements,
                  "Tensors with fewer elements stay float32")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--faces", o->max_faces, "Faces measured, at most")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--name", o->name,
                  "The compact bundle's model name (default: the input's)");
  cmd->add_option("--float32-mantissa-bits", o->float32_mantissa_bits,
                  "Round the large tensors left in float32 to this many of "
                  "float32's 23 mantissa bits (23: unchanged; 15: 2^-16 "
                  "relative, which a compressed bundle stores in 2 of 4 "
                  "bytes); counted in the output change")
      ->check(CLI::Range(0, 23))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "Threads")->capture_default_str();
  cmd->add_flag("--compress", o->compress,
                "Write the bundle compressed (format version 3: xz, weights "
                "in byte planes; lossless, ~2 s more to read)");
  return cmd;
}

// The subcommands' options, filled by the command line.
struct Commands {
  SynthCommandOptions synth;
  EvalBaselinesOptions eval_baselines;
  TrainCommandOptions train;
  EvalCommandOptions eval;
  CompactCommandOptions compact;
  EvalRigOptions eval_rig;
  CLI::App* eval_rig_cmd = nullptr;
  EvalRegisterOptions eval_register;
  CLI::App* eval_register_cmd = nullptr;
  EvalStreamOptions eval_stream;
  std::vector<float> eval_stream_smoothing;  // (min_cutoff_hz, beta) pairs
  CLI::App* eval_stream_cmd = nullptr;
  ClassSupportCommandOptions class_support;
  CLI::App* class_support_cmd = nullptr;
  TuneRigCommandOptions tune_rig;
  CLI::App* tune_rig_cmd = nullptr;
  bool eval_baselines_no_dt = false;
  bool eval_no_dt = false;
};

absl::Status Run(CLI::App* synth_cmd, CLI::App* train_cmd, CLI::App* eval_cmd,
                 CLI::App* eval_baselines_cmd, CLI::App* compact_cmd,
                 const std::string& command_line, Commands& c) {
  QuietMeshIoInfoLog();
  // glibc maps every tensor over 32 MiB afresh; the page faults made gather +
  // linear 5-6x slower. Keep them in the heap.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  if (*synth_cmd) return RunSynth(c.synth);
  if (*train_cmd) {
    at::set_num_threads(c.train.threads);
    c.train.command_line = command_line;
    return RunTrain(c.train);
  }
  if (*eval_cmd) {
    at::set_num_threads(c.eval.threads);
    c.eval.command_line = command_line;
    c.eval.deformation_transfer = !c.eval_no_dt;
    // Split values not given come from the bundle (eval_split.h).
    c.eval.test_fraction_given = eval_cmd->count("--test-fraction") > 0;
    c.eval.val_fraction_given = eval_cmd->count("--val-fraction") > 0;
    c.eval.split_seed_given = eval_cmd->count("--split-seed") > 0;
    return RunEval(c.eval);
  }
  if (c.class_support_cmd != nullptr && *c.class_support_cmd) {
    return RunClassSupport(c.class_support);
  }
  if (c.tune_rig_cmd != nullptr && *c.tune_rig_cmd) {
    at::set_num_threads(c.tune_rig.tuning.threads);
    return RunTuneRig(c.tune_rig);
  }
  if (c.eval_rig_cmd != nullptr && *c.eval_rig_cmd) {
    at::set_num_threads(c.eval_rig.threads);
    c.eval_rig.command_line = command_line;
    return RunEvalRig(c.eval_rig);
  }
  if (c.eval_register_cmd != nullptr && *c.eval_register_cmd) {
    at::set_num_threads(c.eval_register.threads);
    c.eval_register.command_line = command_line;
    return RunEvalRegister(c.eval_register);
  }
  if (c.eval_stream_cmd != nullptr && *c.eval_stream_cmd) {
    at::set_num_threads(c.eval_stream.threads);
    c.eval_stream.command_line = command_line;
    const std::vector<float>& v = c.eval_stream_smoothing;
    for (size_t i = 0; i + 1 < v.size(); i += 2) {
      c.eval_stream.smoothing.push_back(OneEuroOptions{v[i], v[i + 1]});
    }
    if (c.eval_stream.smoothing.empty()) {
      c.eval_stream.smoothing.push_back(OneEuroOptions());
    }
    return RunEvalStream(c.eval_stream);
  }
  if (*compact_cmd) {
    at::set_num_threads(c.compact.threads);
    return RunCompact(c.compact);
  }
  if (*eval_baselines_cmd) {
    c.eval_baselines.deformation_transfer = !c.eval_baselines_no_dt;
    c.eval_baselines.command_line = command_line;
    return RunEvalBaselines(c.eval_baselines);
  }
  return absl::OkStatus();
}

}  // namespace
}  // namespace facetune::trainer

int main(int argc, char** argv) {
  namespace ft = facetune::trainer;
  CLI::App app{
      "facetune-train: datasets, training and evaluation for FaceTuneGAN "
      "expression transfer."};
  app.require_subcommand(1);
  const std::vector<std::string> args(argv, argv + argc);
  const std::string command_line = absl::StrJoin(args, " ");
  ft::Commands c;
  c.synth.ict_dir = ft::DefaultIctDir();
  CLI::App* synth_cmd = ft::AddSynth(app, &c.synth);
  CLI::App* eval_baselines_cmd =
      ft::AddEvalBaselines(app, &c.eval_baselines, &c.eval_baselines_no_dt);
  CLI::App* train_cmd = ft::AddTrain(app, &c.train);
  CLI::App* eval_cmd = ft::AddEval(app, &c.eval, &c.eval_no_dt);
  CLI::App* compact_cmd = ft::AddCompact(app, &c.compact);
  c.eval_rig.ict_dir = ft::DefaultIctDir();
  c.eval_rig_cmd = ft::AddEvalRig(app, &c.eval_rig);
  c.eval_register.ict_dir = ft::DefaultIctDir();
  c.eval_register_cmd = ft::AddEvalRegister(app, &c.eval_register);
  c.class_support_cmd = ft::AddClassSupport(app, &c.class_support);
  c.tune_rig_cmd = ft::AddTuneRig(app, &c.tune_rig);
  c.eval_stream.ict_dir = ft::DefaultIctDir();
  c.eval_stream_cmd =
      ft::AddEvalStream(app, &c.eval_stream, &c.eval_stream_smoothing);
  CLI11_PARSE(app, argc, argv);
  const absl::Status status =
      ft::Run(synth_cmd, train_cmd, eval_cmd, eval_baselines_cmd, compact_cmd,
              command_line, c);
  if (!status.ok()) {
    std::cerr << "facetune-train: " << status.message() << "\n";
    return 1;
  }
  return 0;
}
