#include "trainer/cli_flags.h"

#include <cstdlib>

#include "absl/strings/str_cat.h"

namespace facetune::trainer {

std::string DefaultIctDir() {
  if (const char* env = std::getenv("FACETUNE_DATA_DIR"); env && *env)
    return env;
  return "../shared/data/ict-face";
}

void AddSplitPart(CLI::App* cmd, SplitPart* part) {
  cmd->add_option_function<std::string>(
         "--split",
         [part](const std::string& v) {
           *part = v == "val" ? SplitPart::kValidation : SplitPart::kTest;
         },
         "The split scored: test (once per released bundle) or val (every "
         "choice; docs/evaluation.md)")
      ->check(CLI::IsMember({"test", "val"}))
      ->default_str("test");
}

CLI::App* AddEvalStream(CLI::App& app, EvalStreamOptions* o,
                        std::vector<float>* smoothing) {
  CLI::App* cmd = app.add_subcommand(
      "eval-stream",
      "Score live retargeting (the Retarget stream) on synthetic "
      "performances of held-out subjects: per-frame error and jitter of mesh "
      "frames (clean and noisy; smoothing off and on) against offset copy, "
      "and of ARKit weight frames against ICT's shapes offset-copied; write "
      "report.md and report.json");
  cmd->add_option("--model", o->model_path, "Model bundle (.ftb)")->required();
  cmd->add_option("--data", o->data_dir,
                  "The ict-coupled dataset it was trained on (metadata.json)")
      ->required();
  cmd->add_option("--ict", o->ict_dir,
                  "ICT-FaceKit data directory (env FACETUNE_DATA_DIR)")
      ->capture_default_str();
  cmd->add_option("--report", o->report_dir, "Report directory")->required();
  AddSplitPart(cmd, &o->part);
  cmd->add_option("--avatars", o->avatars, "Held-out avatars")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--seconds", o->performance.seconds, "Performance length")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  cmd->add_option("--fps", o->performance.fps, "Frames per second")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--seed", o->performance.seed, "Performance seed")
      ->capture_default_str();
  cmd->add_option("--noise-mm", o->noise_mm,
                  "Scan noise of the noisy sequences (sd, mm)")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  cmd->add_option("--smoothing", *smoothing,
                  "1-euro settings to score: MIN_CUTOFF_HZ,BETA pairs "
                  "(default: the server's defaults)")
      ->delimiter(',');
  cmd->add_option("--write-sequences", o->sequences_dir,
                  "Also write the frames, truth and take.csv here");
  cmd->add_option("--sequence-format", o->sequence_format,
                  "Mesh format of --write-sequences")
      ->check(CLI::IsMember({"obj", "ply", "drc"}))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "Threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return cmd;
}

CLI::App* AddEvalRig(CLI::App& app, EvalRigOptions* o) {
  CLI::App* cmd = app.add_subcommand(
      "eval-rig",
      "Score a bundle's rigs for held-out faces of an ICT shape set (synth "
      "--expressions ict), each shape on its own support, against ICT's "
      "shapes offset-copied and deformation-transferred, and random sparse "
      "weight combinations; write report.md and report.json");
  cmd->add_option("--model", o->model_path, "Model bundle (.ftb)")->required();
  cmd->add_option("--data", o->data_dir,
                  "ICT shape-set dataset with its metadata.json")
      ->required();
  cmd->add_option("--ict", o->ict_dir,
                  "ICT-FaceKit data directory (env FACETUNE_DATA_DIR)")
      ->capture_default_str();
  cmd->add_option("--report", o->report_dir, "Report directory")->required();
  AddSplitPart(cmd, &o->part);
  cmd->add_option("--combinations", o->combinations,
                  "Random sparse weight combinations scored")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_option("--max-active", o->max_active,
                  "Shapes per combination, at most (uniform from 1)")
      ->check(CLI::Range(1, 53))
      ->capture_default_str();
  cmd->add_option("--combination-seed", o->combination_seed,
                  "Seed of the combinations")
      ->capture_default_str();
  cmd->add_option("--support-mm", o->support_mm,
                  "A shape's support: the vertices its true shape moves by "
                  "more than this, mm")
      ->check(CLI::Range(1e-6, 100.0))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "Threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return cmd;
}

namespace {

// The registration's prior, detail and NICP options.
void AddRegistrationFlags(CLI::App* cmd, RegistrationOptions* r) {
  cmd->add_option("--identity-modes", r->identity_modes,
                  "Identity modes of the registration's prior")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--identity-ridge", r->identity_ridge,
                  "Ridge of the prior's fit (in sds)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  cmd->add_option("--prior-detail-functions", r->detail_functions,
                  "Smooth normal-detail functions fitted beside the identity "
                  "modes after the face check (0: none)")
      ->check(CLI::Range(0, 6706))
      ->capture_default_str();
  cmd->add_option("--prior-detail-sd-mm", r->detail_sd_mm,
                  "Their radius (Gaussian sd), mm")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--prior-detail-ridge", r->detail_ridge,
                  "Ridge on their coefficients")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--prior-detail-identity-ridge", r->detail_identity_ridge,
                  "Ridge on the identity coefficients in that fit")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--nicp-stiffness", r->nicp.stiffness,
                  "NICP's stiffness schedule, decreasing")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--boundary-match-mm", r->nicp.max_boundary_match_distance,
                  "Template rim vertices match the head's boundary within "
                  "this distance (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace

CLI::App* AddEvalRegister(CLI::App& app, EvalRegisterOptions* o) {
  std::string variants;
  const std::vector<std::string> names = RegisterBenchmarkVariants();
  for (size_t i = 0; i < names.size(); ++i) {
    variants += absl::StrCat(i == 0 ? "" : ", ", i, " ", names[i]);
  }
  CLI::App* cmd = app.add_subcommand(
      "eval-register",
      "The any-topology benchmark: held-out faces of an ICT shape set with "
      "smooth detail, rebuilt as heads (remeshed, cropped, with a back of "
      "the head and eyeballs, shuffled, in metres, turned), registered; "
      "registration error against the known correspondence, time per "
      "stage, and the rig carried to each head against ground truth, the "
      "model on the original topology, offset copy and deformation "
      "transfer; write report.md and report.json");
  cmd->add_option("--model", o->model_path, "Model bundle (.ftb)")->required();
  cmd->add_option("--data", o->data_dir,
                  "ICT shape-set dataset with its metadata.json")
      ->required();
  cmd->add_option("--ict", o->ict_dir,
                  "ICT-FaceKit data directory (env FACETUNE_DATA_DIR)")
      ->capture_default_str();
  cmd->add_option("--report", o->report_dir, "Report directory")->required();
  AddSplitPart(cmd, &o->part);
  cmd->add_option("--subjects", o->subjects,
                  "Subjects scored (the first of the part)")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--detail-mm", o->detail_mm,
                  "Smooth detail beyond the identity model, largest "
                  "displacement, mm")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  AddRegistrationFlags(cmd, &o->registration);
  cmd->add_flag("--landmarks", o->landmarks,
                "Give the registration each head's true 68 landmarks (as "
                "`facetune register --landmarks`) instead of aligning it "
                "automatically");
  cmd->add_option("--crop-mm", o->crop_mm,
                  "Forehead band cut from each head, mm (0: none)")
      ->check(CLI::Range(0.0, 100.0))
      ->capture_default_str();
  cmd->add_flag("!--no-back-of-head", o->back_of_head,
                "Heads without the back-of-head shell");
  cmd->add_flag("!--no-eyeballs", o->eyeballs, "Heads without eyeballs");
  cmd->add_option(
         "--variants", o->variants,
         absl::StrCat("Head variants scored (default all): ", variants))
      ->delimiter(',');
  cmd->add_option("--threads", o->threads, "Threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return cmd;
}

CLI::App* AddTuneRig(CLI::App& app, TuneRigCommandOptions* o) {
  CLI::App* cmd = app.add_subcommand(
      "tune-rig",
      "Fit a bundle's class codes (and with --decoder-lr its decoder) to "
      "GenerateRig's objective, each shape's mean error on its support, on "
      "its stored split's training subjects");
  cmd->add_option("--model", o->model_path, "Model bundle (.ftb, float32)")
      ->required();
  cmd->add_option("--data", o->data_dir, "The dataset it was trained on")
      ->required();
  cmd->add_option("--out", o->out_path, "The bundle to write")->required();
  RigTuningOptions& t = o->tuning;
  cmd->add_option("--steps", t.steps, "Adam updates")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--subjects-per-step", t.subjects_per_step,
                  "Training subjects per update (every class of each)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--codes-lr", t.codes_lr,
                  "Adam learning rate of the class codes (0: kept)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--decoder-lr", t.decoder_lr,
                  "Adam learning rate of the decoder (0: kept; it also "
                  "decodes Transfer's styles)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--transfer-weight", t.transfer_weight,
                  "Weight of the term that keeps Transfer from a mesh (each "
                  "subject in each class with another subject's sample's "
                  "style code; 0: the rig alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--neutralize-weight", t.neutralize_weight,
                  "Weight of the term that keeps Neutralize (each training "
                  "sample to the neutral class; 0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--still-weight", t.still_weight,
                  "Weight of the vertices off each shape's support in every "
                  "term (0: the support alone)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--support-mm", t.support_mm,
                  "A shape is scored where it moves by more than this (mm)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--seed", t.seed, "Subject sampling seed")
      ->capture_default_str();
  cmd->add_option("--threads", t.threads, "Threads")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  return cmd;
}

}  // namespace facetune::trainer
