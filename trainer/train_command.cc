#include "trainer/train_command.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/eval/report.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/baselines.h"
#include "trainer/eval_split.h"
#include "trainer/model_bundle.h"
#include "trainer/run_files.h"
#include "trainer/training.h"

namespace facetune::trainer {
namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t)
      .count();
}

nlohmann::json ConfigJson(const TrainOptions& o, const TrainCommandOptions& c) {
  nlohmann::json j;
  j["preset"] = c.preset;
  j["channels"] = o.generator.channels;
  j["content_dim"] = o.generator.content_dim;
  j["style_dim"] = o.generator.style_dim;
  j["mapping"] = o.generator.mapping;
  j["linear_path"] = o.generator.linear_path;
  j["identity_frames"] = o.generator.identity_frames;
  j["identity_frames_level"] = o.generator.identity_frames_level;
  j["residual"] = o.generator.residual;
  j["expression_basis"] = o.class_expression_basis ? "classes" : "pca";
  j["lr_final_fraction"] = o.lr_final_fraction;
  j["batch"] = o.batch;
  j["steps"] = o.steps;
  j["lr"] = o.lr;
  j["weight_decay"] = o.weight_decay;
  j["betas"] = {o.beta1, o.beta2};
  j["seed"] = o.seed;
  j["weights"] = {{"rec", o.weights.rec},
                  {"cyc", o.weights.cyc},
                  {"srec", o.weights.srec},
                  {"adv", o.weights.adv},
                  {"feat", o.weights.feat},
                  {"r1", o.weights.r1},
                  {"laplacian", o.weights.laplacian},
                  {"pair", o.weights.pair},
                  {"pair_class_balance", o.weights.pair_class_balance},
                  {"laplacian_of_change", o.weights.laplacian_of_change}};
  j["data"] = c.data_dir;
  j["split"] = {{"test_fraction", c.split.test_fraction},
                {"val_fraction", c.split.val_fraction},
                {"seed", c.split.split_seed}};
  j["threads"] = c.threads;
  return j;
}

// The data, the networks and the trainer of one `train` run.
struct TrainingRun {
  Dataset dataset;
  HeldOut held_out;
  // Over the validation subjects: what training evaluates (the test
  // subjects are left to `eval`).
  std::vector<Triplet> val_triplets;
  std::vector<int> unseen;  // classes held out of training
  TrainingTopology topology;
  std::unique_ptr<Trainer> trainer;
};

absl::Status CheckDevice(const std::string& device) {
  if (device == "cpu") return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "device \"", device,
      "\" is not supported: this libtorch build is CPU-only, and the sparse "
      "spiral kernels (core/nn/csr_op) have no CUDA implementation yet"));
}

// The preset with the command's overrides, seed and output paths; creates
// the output directory.
absl::StatusOr<TrainOptions> RunOptions(const TrainCommandOptions& options) {
  ASSIGN_OR_RETURN(TrainOptions train, PresetOptions(options.preset));
  RETURN_IF_ERROR(ApplyOverrides(options.overrides, &train));
  ASSIGN_OR_RETURN(const std::vector<std::string> classes,
                   ListFaceScapeClasses(options.data_dir));
  if (SizeStyleCode(static_cast<int>(classes.size()), options.overrides,
                    &train)) {
    std::cout << absl::StrFormat(
        "style code: %d dimensions for %d classes (the local class basis "
        "and %d free modes; --style-dim overrides)\n",
        train.generator.style_dim, static_cast<int>(classes.size()),
        kStyleFreeModes);
  }
  train.seed = options.seed;
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec)
    return absl::PermissionDeniedError("cannot create " + options.out_dir);
  train.csv_path = options.out_dir + "/train.csv";
  train.checkpoint_path = options.out_dir + "/checkpoint.pt";
  if (options.checkpoint_every > 0) {
    train.checkpoint_every = options.checkpoint_every;
  } else if (train.checkpoint_every == 0) {
    train.checkpoint_every = std::max<int64_t>(train.steps / 10, 50);
  }
  return train;
}

// Makes the output directory the run's alone, removes the temporaries a
// killed run left and, for a fresh run, an earlier run's checkpoint (a later
// --resume must not continue that run with this one's log). Its lines, and
// Resume's, are flushed at once: a kill may follow.
absl::Status ClaimOutputDirectory(const TrainCommandOptions& options,
                                  const TrainOptions& train) {
  RETURN_IF_ERROR(LockRunDirectory(options.out_dir));
  ASSIGN_OR_RETURN(const std::vector<std::string> stale,
                   RemoveStaleTemporaries(options.out_dir));
  for (const std::string& path : stale) {
    std::cout << "removed " << path << " (a temporary of a killed run)"
              << std::endl;
  }
  std::error_code ec;
  if (!options.resume && std::filesystem::remove(train.checkpoint_path, ec)) {
    std::cout << "removed the checkpoint of an earlier run (no --resume)"
              << std::endl;
  }
  return absl::OkStatus();
}

// --resume: continues from the checkpoint (from step 0 when there is none:
// a run killed before its first one) and cuts train.csv back to its steps.
absl::Status Resume(const TrainOptions& train, Trainer& trainer) {
  const absl::Status loaded = trainer.LoadCheckpoint(train.checkpoint_path);
  if (absl::IsNotFound(loaded)) {
    std::cout << "no checkpoint at " << train.checkpoint_path
              << ": starting at step 0" << std::endl;
    return absl::OkStatus();
  }
  RETURN_IF_ERROR(loaded);
  ASSIGN_OR_RETURN(const int dropped,
                   TruncateTrainLog(train.csv_path, trainer.step()));
  std::cout << "resumed at step " << trainer.step() << std::endl;
  if (dropped > 0) {
    std::cout << "train.csv: dropped " << dropped
              << " line(s) written after the checkpoint" << std::endl;
  }
  return absl::OkStatus();
}

// Loads the dataset, builds the networks' topology and the trainer
// (resumed from the checkpoint with --resume).
absl::Status PrepareRun(const TrainCommandOptions& options,
                        const TrainOptions& train, TrainingRun* run) {
  auto t0 = std::chrono::steady_clock::now();
  FaceScapeOptions load;
  load.threads = options.threads;
  ASSIGN_OR_RETURN(run->dataset, LoadFaceScape(options.data_dir, load));
  const Dataset& ds = run->dataset;
  run->held_out = SampleHeldOut(ds, options.split);
  const Split& split = run->held_out.split;
  ASSIGN_OR_RETURN(run->unseen, ClassIndices(ds, options.holdout_expressions));
  run->val_triplets =
      SampleTriplets(ds, split.val_subjects, options.split.triplets);
  std::cout << absl::StrFormat(
      "data: %d subjects (%d train, %d validation, %d test), %d meshes, "
      "%.1f s\n",
      static_cast<int>(ds.subjects.size()),
      static_cast<int>(split.train_subjects.size()),
      static_cast<int>(split.val_subjects.size()),
      static_cast<int>(split.test_subjects.size()),
      static_cast<int>(ds.samples.size()), Since(t0));
  if (split.val_subjects.size() < 2) {
    std::cout << "warning: fewer than 2 validation subjects: no evaluation "
                 "during or after training (facetune-train eval scores the "
                 "test split)\n";
  }

  t0 = std::chrono::steady_clock::now();
  const int levels = static_cast<int>(train.generator.channels.size());
  ASSIGN_OR_RETURN(run->topology, BuildTrainingTopology(ds.topology, levels));
  ASSIGN_OR_RETURN(TrainingData data,
                   MakeTrainingData(ds, split.train_subjects, run->topology.net,
                                    run->unseen));
  ASSIGN_OR_RETURN(run->trainer, Trainer::Create(std::move(data), train));
  std::cout << absl::StrFormat("topology: levels %d, built in %.2f s\n", levels,
                               Since(t0));
  if (options.resume) RETURN_IF_ERROR(Resume(train, *run->trainer));
  return absl::OkStatus();
}

// Trains to the last step, evaluating on a few validation triplets (never
// test ones) through FaceModel on the way; returns the training time in
// seconds.
absl::StatusOr<double> Train(const TrainCommandOptions& options,
                             TrainingRun& run) {
  TripletOptions probe_triplets;
  probe_triplets.per_expression = run.trainer->options().eval_triplets;
  const std::vector<Triplet> probe = SampleTriplets(
      run.dataset, run.held_out.split.val_subjects, probe_triplets);
  Trainer::EvalFn evaluate = [&](Trainer& t) -> absl::StatusOr<double> {
    ASSIGN_OR_RETURN(const TransferFn transfer,
                     TrainedTransfer(t, run.topology, run.dataset.expressions,
                                     options.model_name));
    ASSIGN_OR_RETURN(const ErrorSummary s,
                     EvaluateTransfer(run.dataset, probe, transfer));
    return s.overall;
  };
  if (probe.empty()) evaluate = nullptr;
  const bool tty = isatty(STDOUT_FILENO);
  const auto train_start = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(run.trainer->Run(
      [&](const LossReport&, const std::string& line) {
        if (tty) {
          std::cout << "\r" << line << "\x1b[K" << std::flush;
        } else {
          std::cout << line << std::endl;  // plain lines, flushed (logs)
        }
      },
      evaluate));
  if (tty) std::cout << "\n";
  return Since(train_start);
}

// The paper's protocol on the validation triplets: the bundle's model,
// served by FaceModel, next to offset copy (no methods without validation
// triplets).
struct FinalEvaluation {
  MethodReport net, offset;
  std::string unseen_line;  // UnseenSummary
};

absl::StatusOr<FinalEvaluation> Evaluate(const TrainingRun& run,
                                         const BundleContents& bundle) {
  const Dataset& ds = run.dataset;
  const std::vector<Triplet>& triplets = run.val_triplets;
  FinalEvaluation e;
  if (triplets.empty()) return e;
  ASSIGN_OR_RETURN(const std::shared_ptr<const FaceModel> model,
                   FaceModel::Create(bundle));
  e.net.name = "FaceTuneGAN";
  e.net.inputs = kInputsMeshAlone;
  e.offset.name = "offset copy";
  e.offset.inputs = kInputsMeshAndNeutral;
  ASSIGN_OR_RETURN(e.net.transfer,
                   EvaluateTransfer(ds, triplets, FaceModelTransfer(model)));
  ASSIGN_OR_RETURN(e.offset.transfer,
                   EvaluateTransfer(ds, triplets, OffsetCopy()));
  std::cout << absl::StrFormat(
      "validation E_transfer: FaceTuneGAN %.4f mm, offset copy %.4f mm "
      "(ratio %.3f)\n",
      e.net.transfer.overall, e.offset.transfer.overall,
      e.net.transfer.overall / e.offset.transfer.overall);
  e.unseen_line =
      UnseenSummary(ds, run.unseen, e.net.transfer, e.offset.transfer);
  if (!e.unseen_line.empty()) std::cout << e.unseen_line << "\n";
  return e;
}

// Writes report.md, report.json and model.ftb (the bundle with the training
// config and the evaluation).
absl::Status WriteOutputs(const TrainCommandOptions& options,
                          const TrainingRun& run, double train_seconds,
                          const FinalEvaluation& e, BundleContents bundle) {
  const TrainOptions& train = run.trainer->options();
  nlohmann::json config = ConfigJson(train, options);
  config["unseen_expressions"] = options.holdout_expressions;
  config["train_seconds"] = train_seconds;
  config["command"] = options.command_line;
  bundle.training_config_json = config.dump(1);

  const Split& split = run.held_out.split;
  bundle.split = ToBundleSplit(run.dataset, options.split, split);
  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.split = SplitPartName(SplitPart::kValidation);
  ctx.test_subjects = static_cast<int>(split.val_subjects.size());
  ctx.triplets = static_cast<int>(run.val_triplets.size());
  ctx.dataset_fingerprint = bundle.split->dataset_fingerprint;
  ctx.extra["split"] = absl::StrFormat(
      "%d train, %d validation, %d test subjects (test fraction %g, "
      "validation fraction %g, seed %d), stored in the bundle; the test "
      "subjects are scored by facetune-train eval",
      split.train_subjects.size(), split.val_subjects.size(),
      split.test_subjects.size(), options.split.test_fraction,
      options.split.val_fraction, options.split.split_seed);
  ctx.extra["preset"] = options.preset;
  ctx.extra["training"] =
      absl::StrFormat("%d steps of batch %d in %.0f s, %d threads", train.steps,
                      train.batch, train_seconds, options.threads);
  if (!e.unseen_line.empty()) ctx.extra["unseen styles"] = e.unseen_line;
  std::vector<MethodReport> methods;
  if (!run.val_triplets.empty()) methods = {e.net, e.offset};
  const std::vector<std::string>& classes = run.dataset.expressions;
  bundle.evaluation_json = ReportJson(classes, methods, ctx);
  RETURN_IF_ERROR(WriteFileAtomically(options.out_dir + "/report.md",
                                      ReportMarkdown(classes, methods, ctx)));
  RETURN_IF_ERROR(WriteFileAtomically(options.out_dir + "/report.json",
                                      bundle.evaluation_json));
  ASSIGN_OR_RETURN(const std::string bytes, SerializeBundle(bundle));
  RETURN_IF_ERROR(
      WriteDurably(options.out_dir + "/model.ftb", bytes, "bundle"));
  std::cout << "bundle: " << options.out_dir << "/model.ftb\n";
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<int>> ClassIndices(
    const Dataset& ds, const std::vector<std::string>& names) {
  std::vector<int> out;
  for (const std::string& n : names) {
    const auto it = std::find(ds.expressions.begin(), ds.expressions.end(), n);
    if (it == ds.expressions.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown expression \"", n, "\" (the dataset has ",
                       absl::StrJoin(ds.expressions, ", "), ")"));
    }
    if (it == ds.expressions.begin()) {
      return absl::InvalidArgumentError("the neutral class cannot be held out");
    }
    out.push_back(static_cast<int>(it - ds.expressions.begin()));
  }
  return out;
}

std::string UnseenSummary(const Dataset& ds, const std::vector<int>& unseen,
                          const ErrorSummary& net, const ErrorSummary& offset) {
  if (unseen.empty()) return "";
  std::vector<int> seen;
  for (int c = 1; c < static_cast<int>(ds.expressions.size()); ++c) {
    if (std::find(unseen.begin(), unseen.end(), c) == unseen.end())
      seen.push_back(c);
  }
  std::vector<std::string> names;
  for (int c : unseen) names.push_back(ds.expressions[c]);
  const ErrorSummary nu = Restrict(net, unseen), ou = Restrict(offset, unseen);
  const ErrorSummary ns = Restrict(net, seen), os = Restrict(offset, seen);
  return absl::StrFormat(
      "unseen expressions (%s): E_transfer %.4f mm vs offset copy %.4f mm "
      "(ratio "
      "%.3f); seen: %.4f mm vs %.4f mm (ratio %.3f)",
      absl::StrJoin(names, ", "), nu.overall, ou.overall,
      ou.overall > 0 ? nu.overall / ou.overall : 0.0, ns.overall, os.overall,
      os.overall > 0 ? ns.overall / os.overall : 0.0);
}

absl::Status RunTrain(const TrainCommandOptions& options) {
  RETURN_IF_ERROR(CheckDevice(options.device));
  ASSIGN_OR_RETURN(const TrainOptions train, RunOptions(options));
  RETURN_IF_ERROR(ClaimOutputDirectory(options, train));
  if (options.resume)
    RETURN_IF_ERROR(CheckCheckpointFile(train.checkpoint_path));
  TrainingRun run;
  RETURN_IF_ERROR(PrepareRun(options, train, &run));
  ASSIGN_OR_RETURN(const double train_seconds, Train(options, run));
  BundleContents bundle = MakeBundle(
      *run.trainer, run.topology, run.dataset.expressions, options.model_name);
  bundle.class_support =
      ClassSupportWeights(run.dataset, run.held_out.split.train_subjects);
  ASSIGN_OR_RETURN(const FinalEvaluation evaluation, Evaluate(run, bundle));
  return WriteOutputs(options, run, train_seconds, evaluation,
                      std::move(bundle));
}

}  // namespace facetune::trainer
