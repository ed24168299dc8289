#include "trainer/train_command.h"

#include <torch/serialize.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/data/dataset.h"
#include "core/eval/report.h"
#include "core/model/bundle.h"
#include "core/topology/hierarchy.h"
#include "core/topology/serialize.h"
#include "core/topology/spiral.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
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
  j["split"] = {{"test_fraction", c.test_fraction}, {"seed", c.split_seed}};
  j["threads"] = c.threads;
  return j;
}

}  // namespace

absl::StatusOr<std::vector<int>> ClassIndices(const Dataset& ds,
                                              const std::vector<std::string>& names) {
  std::vector<int> out;
  for (const std::string& n : names) {
    const auto it = std::find(ds.expressions.begin(), ds.expressions.end(), n);
    if (it == ds.expressions.end()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown expression \"", n, "\" (the dataset has ",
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
    if (std::find(unseen.begin(), unseen.end(), c) == unseen.end()) seen.push_back(c);
  }
  std::vector<std::string> names;
  for (int c : unseen) names.push_back(ds.expressions[c]);
  const ErrorSummary nu = Restrict(net, unseen), ou = Restrict(offset, unseen);
  const ErrorSummary ns = Restrict(net, seen), os = Restrict(offset, seen);
  return absl::StrFormat(
      "unseen expressions (%s): E_transfer %.4f mm vs offset copy %.4f mm (ratio "
      "%.3f); seen: %.4f mm vs %.4f mm (ratio %.3f)",
      absl::StrJoin(names, ", "), nu.overall, ou.overall,
      ou.overall > 0 ? nu.overall / ou.overall : 0.0, ns.overall, os.overall,
      os.overall > 0 ? ns.overall / os.overall : 0.0);
}

absl::Status RunTrain(const TrainCommandOptions& options) {
  if (options.device != "cpu") {
    return absl::InvalidArgumentError(absl::StrCat(
        "device \"", options.device,
        "\" is not supported: this libtorch build is CPU-only, and the sparse "
        "spiral kernels (core/nn/csr_op) have no CUDA implementation yet"));
  }
  ASSIGN_OR_RETURN(TrainOptions train, PresetOptions(options.preset));
  if (options.steps >= 0) train.steps = options.steps;
  if (options.batch > 0) train.batch = options.batch;
  if (options.lr > 0) train.lr = options.lr;
  if (options.content_dim > 0) train.generator.content_dim = options.content_dim;
  if (options.style_dim > 0) train.generator.style_dim = options.style_dim;
  if (options.linear_path >= 0) train.generator.linear_path = options.linear_path != 0;
  if (options.identity_frames >= 0) {
    train.generator.identity_frames = options.identity_frames != 0;
  }
  if (options.residual >= 0) train.generator.residual = options.residual != 0;
  if (train.generator.identity_frames && !train.generator.linear_path) {
    return absl::InvalidArgumentError(
        "--identity-frames 1 needs the linear path (--linear-path 1)");
  }
  if (options.pair_weight >= 0) train.weights.pair = options.pair_weight;
  if (options.laplacian_weight >= 0)
    train.weights.laplacian = options.laplacian_weight;
  if (!options.expression_basis.empty()) {
    train.class_expression_basis = options.expression_basis == "classes";
  }
  if (!options.laplacian_target.empty()) {
    train.weights.laplacian_of_change = options.laplacian_target == "change";
  }
  if (options.pair_class_balance >= 0) {
    train.weights.pair_class_balance = options.pair_class_balance;
  }
  if (options.adv_weight >= 0) train.weights.adv = options.adv_weight;
  if (options.feat_weight >= 0) train.weights.feat = options.feat_weight;
  if (options.lr_final_fraction > 0) train.lr_final_fraction = options.lr_final_fraction;
  train.seed = options.seed;
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec) return absl::PermissionDeniedError("cannot create " + options.out_dir);
  train.csv_path = options.out_dir + "/train.csv";
  train.checkpoint_path = options.out_dir + "/checkpoint.pt";
  if (train.checkpoint_every == 0) train.checkpoint_every = std::max<int64_t>(train.steps / 10, 50);

  auto t0 = std::chrono::steady_clock::now();
  FaceScapeOptions load;
  load.threads = options.threads;
  ASSIGN_OR_RETURN(const Dataset ds, LoadFaceScape(options.data_dir, load));
  const Split split = SplitBySubject(ds, options.test_fraction, options.split_seed);
  ASSIGN_OR_RETURN(const std::vector<int> unseen,
                   ClassIndices(ds, options.holdout_expressions));
  std::cout << absl::StrFormat(
      "data: %d subjects (%d train, %d held out), %d meshes, %.1f s\n",
      static_cast<int>(ds.subjects.size()),
      static_cast<int>(split.train_subjects.size()),
      static_cast<int>(split.test_subjects.size()),
      static_cast<int>(ds.samples.size()), Since(t0));

  t0 = std::chrono::steady_clock::now();
  HierarchyOptions hopt;
  hopt.levels = static_cast<int>(train.generator.channels.size());
  ASSIGN_OR_RETURN(const MeshHierarchy hierarchy, BuildHierarchy(ds.topology, hopt));
  ASSIGN_OR_RETURN(const std::vector<Spirals> spirals,
                   ComputeHierarchySpirals(hierarchy));
  ASSIGN_OR_RETURN(std::shared_ptr<const NetTopology> topo,
                   MakeNetTopology(hierarchy, spirals));
  ASSIGN_OR_RETURN(TrainingData data,
                   MakeTrainingData(ds, split.train_subjects, topo, unseen));
  ASSIGN_OR_RETURN(std::unique_ptr<Trainer> trainer,
                   Trainer::Create(std::move(data), train));
  std::cout << absl::StrFormat("topology: levels %d, built in %.2f s\n",
                               hopt.levels, Since(t0));
  if (options.resume) {
    RETURN_IF_ERROR(trainer->LoadCheckpoint(train.checkpoint_path));
    std::cout << "resumed at step " << trainer->step() << "\n";
  }

  // Periodic held-out evaluation on a few triplets.
  TripletOptions quick_triplets;
  quick_triplets.per_expression = train.eval_triplets;
  const std::vector<Triplet> probe =
      SampleTriplets(ds, split.test_subjects, quick_triplets);
  Trainer::EvalFn evaluate = [&](Trainer& t) -> absl::StatusOr<double> {
    ASSIGN_OR_RETURN(const ErrorSummary s,
                     EvaluateTransfer(ds, probe, t.TransferFunction()));
    return s.overall;
  };
  const bool tty = isatty(STDOUT_FILENO);
  const auto train_start = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(trainer->Run(
      [&](const LossReport&, const std::string& line) {
        if (tty) {
          std::cout << "\r" << line << "\x1b[K" << std::flush;
        } else {
          std::cout << line << std::endl;  // plain lines, flushed (logs)
        }
      },
      evaluate));
  if (tty) std::cout << "\n";
  const double train_seconds = Since(train_start);

  // Final evaluation with the paper's protocol.
  TripletOptions final_triplets;
  final_triplets.per_expression = options.eval_triplets;
  const std::vector<Triplet> triplets =
      SampleTriplets(ds, split.test_subjects, final_triplets);
  MethodReport net, offset;
  net.name = "FaceTuneGAN";
  offset.name = "offset copy";
  ASSIGN_OR_RETURN(net.transfer, EvaluateTransfer(ds, triplets, trainer->TransferFunction()));
  ASSIGN_OR_RETURN(offset.transfer, EvaluateTransfer(ds, triplets, OffsetCopy()));
  std::cout << absl::StrFormat(
      "held-out E_transfer: FaceTuneGAN %.4f mm, offset copy %.4f mm (ratio %.3f)\n",
      net.transfer.overall, offset.transfer.overall,
      net.transfer.overall / offset.transfer.overall);
  const std::string unseen_line = UnseenSummary(ds, unseen, net.transfer, offset.transfer);
  if (!unseen_line.empty()) std::cout << unseen_line << "\n";

  // The bundle.
  BundleContents b;
  b.name = options.model_name;
  b.version = 1;
  b.architecture.channels = train.generator.channels;
  b.architecture.content_dim = train.generator.content_dim;
  b.architecture.style_dim = train.generator.style_dim;
  b.architecture.hidden = train.generator.hidden;
  b.architecture.mapping = train.generator.mapping;
  b.architecture.linear_path = train.generator.linear_path;
  b.architecture.identity_frames = train.generator.identity_frames;
  b.architecture.identity_frames_level =
      static_cast<int32_t>(train.generator.identity_frames_level);
  b.architecture.residual = train.generator.residual;
  b.architecture.hierarchy_levels = hopt.levels;
  b.architecture.hierarchy_factor = hopt.factor;
  b.template_mesh = ds.topology;
  b.hierarchy = SerializeHierarchy(hierarchy);
  for (const Spirals& s : spirals) b.level_spirals.push_back(SerializeSpirals(s));
  const TrainingData& d = trainer->data();
  b.mean = Eigen::Map<const Positions>(d.mean.data_ptr<float>(), d.mean.size(0), 3);
  b.std = Eigen::Map<const Positions>(d.std.data_ptr<float>(), d.std.size(0), 3);
  b.expressions = ds.expressions;
  b.neutral_expression = 0;
  b.class_styles = trainer->ClassStyles();
  {
    std::ostringstream weights;
    torch::save(trainer->generator(), weights);
    b.generator_weights = weights.str();
  }
  nlohmann::json config = ConfigJson(train, options);
  config["unseen_expressions"] = options.holdout_expressions;
  config["train_seconds"] = train_seconds;
  config["command"] = options.command_line;
  b.training_config_json = config.dump(1);

  ReportContext ctx;
  ctx.dataset = options.data_dir;
  ctx.command = options.command_line;
  ctx.test_subjects = static_cast<int>(split.test_subjects.size());
  ctx.triplets = static_cast<int>(triplets.size());
  ctx.extra["preset"] = options.preset;
  ctx.extra["training"] = absl::StrFormat("%d steps of batch %d in %.0f s, %d threads",
                                          train.steps, train.batch, train_seconds,
                                          options.threads);
  if (!unseen_line.empty()) ctx.extra["unseen styles"] = unseen_line;
  const std::vector<MethodReport> methods = {net, offset};
  b.evaluation_json = ReportJson(ds.expressions, methods, ctx);
  RETURN_IF_ERROR(WriteFileAtomically(options.out_dir + "/report.md",
                                      ReportMarkdown(ds.expressions, methods, ctx)));
  RETURN_IF_ERROR(WriteFileAtomically(options.out_dir + "/report.json", b.evaluation_json));
  RETURN_IF_ERROR(WriteBundle(options.out_dir + "/model.ftb", b));
  std::cout << "bundle: " << options.out_dir << "/model.ftb\n";
  return absl::OkStatus();
}

}  // namespace facetune
