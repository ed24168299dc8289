// facetune-train: datasets, training and evaluation.
//
//   facetune-train synth --out DIR [...]             the ict-coupled benchmark
//   facetune-train eval-baselines --data DIR --report OUT
//   facetune-train train --data DIR --out DIR [--preset smoke|quick|default]
//   facetune-train eval --model model.ftb --data DIR --report OUT
#include <cstdlib>
#include <iostream>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/strings/str_join.h"
#include "core/mesh/mesh_io.h"
#include "trainer/eval_baselines_command.h"
#include "trainer/synth_command.h"
#include "trainer/eval_command.h"
#include "trainer/train_command.h"

#include <malloc.h>
#include <ATen/Parallel.h>

namespace {

std::string DefaultIctDir() {
  if (const char* env = std::getenv("FACETUNE_DATA_DIR"); env && *env) return env;
  return "../shared/data/ict-face";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "facetune-train: datasets, training and evaluation for FaceTuneGAN "
      "expression transfer."};
  app.require_subcommand(1);
  std::vector<std::string> args(argv, argv + argc);
  const std::string command_line = absl::StrJoin(args, " ");

  facetune::SynthCommandOptions synth;
  synth.ict_dir = DefaultIctDir();
  CLI::App* synth_cmd = app.add_subcommand(
      "synth",
      "Generate the ict-coupled benchmark (FaceScape layout + metadata.json) "
      "and measure offset copy against the style error floor");
  synth_cmd->add_option("--out", synth.out_dir, "Output dataset directory")
      ->required();
  synth_cmd->add_option("--ict", synth.ict_dir,
                        "ICT-FaceKit data directory (env FACETUNE_DATA_DIR)")
      ->capture_default_str();
  synth_cmd->add_option("--subjects", synth.synth.subjects, "Number of subjects")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  synth_cmd->add_option("--seed", synth.synth.seed, "Random seed")->capture_default_str();
  synth_cmd->add_option("--sigma", synth.synth.identity_sigma,
                        "Identity coefficient sd (in mode sds)")
      ->capture_default_str();
  synth_cmd->add_option("--scale-gain", synth.synth.scale_gain,
                        "Amplification of local size differences")
      ->capture_default_str();
  synth_cmd->add_option("--scale-exponent", synth.synth.scale_exponent,
                        "Exponent of the size law")
      ->capture_default_str();
  synth_cmd->add_option("--rotation-gain", synth.synth.rotation_gain,
                        "Amplification of normal rotation")
      ->capture_default_str();
  synth_cmd->add_option("--pivot-shift", synth.synth.pivot_shift_mm,
                        "sd of the identity-specific jaw pivot shift, mm")
      ->capture_default_str();
  synth_cmd->add_option("--intensity-sigma", synth.synth.intensity_sigma,
                        "Log-normal sd of per-subject expression intensity")
      ->capture_default_str();
  synth_cmd->add_option("--asymmetry-sigma", synth.synth.asymmetry_sigma,
                        "sd of per-subject left/right asymmetry")
      ->capture_default_str();
  synth_cmd->add_option("--threads", synth.synth.threads, "Worker threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  synth_cmd->add_option("--test-fraction", synth.test_fraction,
                        "Held-out subject fraction for the measurement")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  synth_cmd->add_option("--split-seed", synth.split_seed, "Split seed")
      ->capture_default_str();
  synth_cmd->add_option("--triplets", synth.triplets.per_expression,
                        "Transfer triplets per expression")
      ->capture_default_str();
  synth_cmd->add_option("--contact-sheet", synth.contact_sheet,
                        "Write a PNG contact sheet of one held-out subject");

  facetune::EvalBaselinesOptions eval;
  CLI::App* eval_cmd = app.add_subcommand(
      "eval-baselines",
      "Score offset copy, deformation transfer and the class-mean neutralizer "
      "on held-out subjects; write report.md, report.json, error_maps.png");
  eval_cmd->add_option("--data", eval.data_dir, "Dataset (FaceScape layout)")
      ->required();
  eval_cmd->add_option("--report", eval.report_dir, "Report directory")->required();
  eval_cmd->add_option("--test-fraction", eval.test_fraction, "Held-out fraction")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  eval_cmd->add_option("--split-seed", eval.split_seed, "Split seed")
      ->capture_default_str();
  eval_cmd->add_option("--triplets", eval.triplets.per_expression,
                       "Transfer triplets per expression")
      ->capture_default_str();
  eval_cmd->add_option("--threads", eval.threads, "Reader threads")
      ->capture_default_str();
  eval_cmd->add_option("--error-maps", eval.error_map_rows,
                       "Triplets drawn in error_maps.png")
      ->capture_default_str();
  bool no_dt = false;
  eval_cmd->add_flag("--no-deformation-transfer", no_dt,
                     "Skip deformation transfer (slower baseline)");

  facetune::TrainCommandOptions train;
  CLI::App* train_cmd = app.add_subcommand(
      "train",
      "Train FaceTuneGAN on a dataset (FaceScape layout); writes model.ftb, "
      "report.md/json, train.csv and checkpoint.pt to --out");
  train_cmd->add_option("--data", train.data_dir, "Dataset directory")->required();
  train_cmd->add_option("--out", train.out_dir, "Output directory")->required();
  train_cmd->add_option("--preset", train.preset, "smoke (CI), quick, default (ours, docs/training.md), paper (the paper as is)")
      ->check(CLI::IsMember({"smoke", "quick", "default", "paper"}))
      ->capture_default_str();
  train_cmd->add_option("--steps", train.steps, "Generator updates (overrides the preset)");
  train_cmd->add_option("--batch", train.batch, "Batch size (overrides the preset)");
  train_cmd->add_option("--lr", train.lr, "Adam learning rate (overrides the preset)");
  train_cmd->add_option("--content-dim", train.content_dim,
                        "Content code length (overrides the preset)");
  train_cmd->add_option("--style-dim", train.style_dim,
                        "Style code length (overrides the preset)");
  train_cmd->add_option("--linear-path", train.linear_path,
                        "1: PCA-initialized linear paths beside the spiral "
                        "networks, 0: the paper's network (overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  train_cmd->add_option("--identity-frames", train.identity_frames,
                        "1: per-vertex 3x3 frames, linear in the content code, "
                        "applied to the linear expression offsets (needs the "
                        "linear path; overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  train_cmd->add_option("--residual", train.residual,
                        "1: residual translation, x + G(c, s) - G(c, s_x), in "
                        "the paired loss, evaluation and the served bundle; "
                        "0: G(c, s) (overrides the preset)")
      ->check(CLI::IsMember({0, 1}));
  train_cmd->add_option("--pair-weight", train.pair_weight,
                        "Weight of the paired transfer loss, 0 = the paper's "
                        "unpaired objective (overrides the preset)");
  train_cmd
      ->add_option("--expression-basis", train.expression_basis,
                   "The linear path's expression basis: pca (global modes "
                   "of the offsets) or classes (the classes' mean offsets "
                   "first, then PCA of the rest) (overrides the preset)")
      ->check(CLI::IsMember({"pca", "classes"}));
  train_cmd
      ->add_option("--laplacian-weight", train.laplacian_weight,
                   "Weight of the Laplacian smoothing term, mm "
                   "(overrides the preset)")
      ->check(CLI::NonNegativeNumber);
  train_cmd
      ->add_option("--laplacian-target", train.laplacian_target,
                   "What the Laplacian term smooths: mesh (the "
                   "translated mesh, the paper) or change (its "
                   "displacement from the content face) (overrides the "
                   "preset)")
      ->check(CLI::IsMember({"mesh", "change"}));
  train_cmd
      ->add_option("--pair-class-balance", train.pair_class_balance,
                   "Exponent p of the paired loss's class balance: a "
                   "sample's term weighted by (m_k / m)^-p, m_k its "
                   "class's mean offset from neutral; 0 = unweighted "
                   "(overrides the preset)")
      ->check(CLI::Range(0.0, 4.0));
  train_cmd->add_option(
      "--adv-weight", train.adv_weight,
      "Weight of the adversarial loss (overrides the preset)");
  train_cmd->add_option("--feat-weight", train.feat_weight,
                        "Weight of the feature-matching loss (overrides the preset)");
  train_cmd->add_option("--lr-final", train.lr_final_fraction,
                        "Cosine-decay the learning rate to this fraction of "
                        "--lr (1 = constant; overrides the preset)");
  train_cmd->add_option("--seed", train.seed, "Random seed")->capture_default_str();
  train_cmd->add_option("--threads", train.threads,
                        "libtorch intra-op threads (libtorch sees 1 core here otherwise)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  train_cmd->add_flag("--resume", train.resume, "Continue from <out>/checkpoint.pt");
  train_cmd->add_option("--device", train.device, "cpu (cuda needs a CUDA libtorch)")
      ->capture_default_str();
  train_cmd->add_option("--test-fraction", train.test_fraction, "Held-out fraction")
      ->capture_default_str();
  train_cmd->add_option("--split-seed", train.split_seed, "Split seed")
      ->capture_default_str();
  train_cmd->add_option("--eval-triplets", train.eval_triplets,
                        "Final evaluation triplets per expression")
      ->capture_default_str();
  train_cmd->add_option("--name", train.model_name, "Model name in the bundle")
      ->capture_default_str();
  train_cmd->add_option("--holdout-expressions", train.holdout_expressions,
                        "Comma-separated expression classes left out of training; "
                        "their transfer (unseen styles) is reported separately")
      ->delimiter(',');

  facetune::EvalCommandOptions evalm;
  CLI::App* evalm_cmd = app.add_subcommand(
      "eval",
      "Score a model bundle on a dataset of its topology (E_transfer, E_rec, "
      "E_neu, E_id_decomp) next to offset copy and deformation transfer; write report.md/json and "
      "error_maps.png");
  evalm_cmd->add_option("--model", evalm.model_path, "Model bundle (model.ftb)")
      ->required();
  evalm_cmd->add_option("--data", evalm.data_dir, "Dataset (FaceScape layout)")
      ->required();
  evalm_cmd->add_option("--report", evalm.report_dir, "Report directory")->required();
  evalm_cmd->add_option("--test-fraction", evalm.test_fraction, "Held-out fraction")
      ->capture_default_str();
  evalm_cmd->add_option("--split-seed", evalm.split_seed, "Split seed")
      ->capture_default_str();
  evalm_cmd->add_option("--triplets", evalm.triplets.per_expression,
                        "Transfer triplets per expression")
      ->capture_default_str();
  evalm_cmd->add_option("--threads", evalm.threads, "Threads")->capture_default_str();
  evalm_cmd
      ->add_option("--support-mm", evalm.support_mm,
                   "Also score TransferRelative keeping the source's "
                   "support with this threshold (mm; 0: skip)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  bool evalm_no_dt = false;
  evalm_cmd->add_flag("--no-deformation-transfer", evalm_no_dt,
                      "Skip the deformation-transfer baseline (slower)");

  CLI11_PARSE(app, argc, argv);
  facetune::QuietMeshIoInfoLog();
  // glibc maps every tensor over 32 MiB afresh; the page faults made gather +
  // linear 5-6x slower. Keep them in the heap.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);

  absl::Status status;
  if (*synth_cmd) {
    status = facetune::RunSynth(synth);
  } else if (*train_cmd) {
    at::set_num_threads(train.threads);
    train.command_line = command_line;
    status = facetune::RunTrain(train);
  } else if (*evalm_cmd) {
    at::set_num_threads(evalm.threads);
    evalm.command_line = command_line;
    evalm.deformation_transfer = !evalm_no_dt;
    status = facetune::RunEval(evalm);
  } else if (*eval_cmd) {
    eval.deformation_transfer = !no_dt;
    eval.command_line = command_line;
    status = facetune::RunEvalBaselines(eval);
  }
  if (!status.ok()) {
    std::cerr << "facetune-train: " << status.message() << "\n";
    return 1;
  }
  return 0;
}
