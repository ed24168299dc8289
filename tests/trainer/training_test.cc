#include "trainer/training.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/data/ict_synth.h"
#include "core/model/architecture.h"
#include "core/util/file.h"
#include "gtest/gtest.h"
#include "tests/testing/test_data.h"
#include "trainer/model_bundle.h"
#include "trainer/presets.h"
#include "trainer/training_data.h"

namespace facetune::trainer {
namespace {

// Six synthetic subjects, built once.
const Dataset& Data() {
  static const Dataset* ds = [] {
    auto model = LoadIctModel(testing::IctDataDir());
    if (!model.ok()) std::abort();
    SynthOptions o;
    o.subjects = 6;
    auto synth = IctSynth::Create(*std::move(model), o);
    auto d = GenerateIctCoupled(*synth, testing::TempDir() + "/train-data");
    if (!d.ok()) std::abort();
    return new Dataset(*std::move(d));
  }();
  return *ds;
}

// The smoke preset's hierarchy levels.
constexpr int kLevels = 4;

std::unique_ptr<Trainer> MakeTrainer(int64_t steps, bool ours = false,
                                     bool class_basis = false) {
  auto opt = PresetOptions("smoke");
  EXPECT_TRUE(opt.ok());
  opt->steps = steps;
  opt->class_expression_basis = class_basis;
  opt->log_every = 5;
  if (ours) {  // the default preset's extensions at smoke size
    opt->generator.linear_path = true;
    opt->generator.identity_frames = true;
    opt->generator.identity_frames_level = 1;
    opt->generator.residual = true;
    opt->generator.content_dim = 8;
    opt->generator.style_dim = 4;
    opt->weights.pair = 1.0;
    opt->lr_warmup_steps = 5;
    opt->lr_final_fraction = 0.1;
  }
  auto topology = BuildTrainingTopology(Data().topology, kLevels);
  EXPECT_TRUE(topology.ok()) << topology.status();
  auto data = MakeTrainingData(Data(), {0, 1, 2, 3, 4}, topology->net);
  EXPECT_TRUE(data.ok()) << data.status();
  auto t = Trainer::Create(*std::move(data), *opt);
  EXPECT_TRUE(t.ok()) << t.status();
  return *std::move(t);
}

// The trainer's current generator as the bundle `train` writes, served by
// FaceModel (what the trainer's evaluation scores).
absl::StatusOr<TransferFn> ServedTransfer(Trainer& t) {
  auto topology = BuildTrainingTopology(Data().topology, kLevels);
  if (!topology.ok()) return topology.status();
  return TrainedTransfer(t, *topology, Data().expressions, "test");
}

TEST(PresetsTest, StyleCodeGrowsForManyClasses) {
  TrainOptions o = PresetOptions("default").value();
  ASSERT_EQ(o.generator.style_dim, 32);
  EXPECT_FALSE(SizeStyleCode(20, {}, &o));  // FaceScape's 20 fit
  EXPECT_EQ(o.generator.style_dim, 32);
  EXPECT_TRUE(SizeStyleCode(54, {}, &o));  // the ICT shape set
  EXPECT_EQ(o.generator.style_dim, 64);
  TrainOptions given = PresetOptions("default").value();
  TrainOverrides style;
  style.style_dim = 40;
  ASSERT_TRUE(ApplyOverrides(style, &given).ok());
  EXPECT_FALSE(SizeStyleCode(54, style, &given));  // --style-dim wins
  EXPECT_EQ(given.generator.style_dim, 40);
  TrainOptions paper = PresetOptions("paper").value();
  EXPECT_FALSE(SizeStyleCode(54, {}, &paper));  // no class basis
}

TEST(TrainerTest, LossesFallAndStayFinite) {
  std::unique_ptr<Trainer> t = MakeTrainer(60);
  std::vector<LossReport> logged;
  ASSERT_TRUE(t->Run([&](const LossReport& r,
                         const std::string&) { logged.push_back(r); },
                     nullptr)
                  .ok());
  ASSERT_GE(logged.size(), 10u);
  for (const LossReport& r : logged) {
    EXPECT_TRUE(std::isfinite(r.g_loss) && std::isfinite(r.d_loss)) << r.step;
  }
  // Reconstruction (mm) falls well below its start within 60 steps.
  EXPECT_LT(logged.back().rec, 0.7 * logged.front().rec)
      << logged.front().rec << " -> " << logged.back().rec;
  EXPECT_EQ(t->step(), 60);
}

TEST(TrainerTest, PairClassWeightsFollowTheClassesOffsets) {
  std::unique_ptr<Trainer> t = MakeTrainer(0);
  const TrainingData& d = t->data();
  const torch::Tensor ones = PairClassWeights(d, 0.0);
  EXPECT_TRUE(torch::equal(ones, torch::ones({d.num_classes})));
  const torch::Tensor w = PairClassWeights(d, 1.0);
  ASSERT_EQ(w.size(0), d.num_classes);
  EXPECT_NEAR(w.mean().item<double>(), 1.0, 1e-5);
  // Each expression's mean offset from the subject's neutral (mm): the
  // weights at p = 1 are inversely proportional to it.
  auto pairs = d.pair_index.accessor<int64_t, 2>();
  std::vector<double> m(d.num_classes, 0.0);
  for (int64_t c = 1; c < d.num_classes; ++c) {
    for (int64_t s = 0; s < d.pair_index.size(0); ++s) {
      m[c] += (d.positions[pairs[s][c]] - d.positions[pairs[s][0]])
                  .norm(2, 1)
                  .mean()
                  .item<double>() /
              d.pair_index.size(0);
    }
  }
  const auto largest = std::max_element(m.begin() + 1, m.end()) - m.begin();
  const auto smallest = std::min_element(m.begin() + 1, m.end()) - m.begin();
  ASSERT_GT(m[largest], 2 * m[smallest]);
  EXPECT_NEAR(w[smallest].item<double>() / w[largest].item<double>(),
              m[largest] / m[smallest], 1e-3 * m[largest] / m[smallest]);
  // p = 0.5: the square root of that ratio.
  const torch::Tensor half = PairClassWeights(d, 0.5);
  EXPECT_NEAR(half[smallest].item<double>() / half[largest].item<double>(),
              std::sqrt(m[largest] / m[smallest]), 1e-3);
}

TEST(TrainerTest, ClassExpressionBasisStartsWithTheClassMeanOffsets) {
  // style_dim 4 at this size: the linear expression basis is the mean
  // offsets of classes 1..4 (normalized), in order.
  std::unique_ptr<Trainer> t =
      MakeTrainer(0, /*ours=*/true, /*class_basis=*/true);
  const TrainingData& d = t->data();
  torch::Tensor lin_s;
  for (const auto& b : t->generator()->named_buffers()) {
    if (b.key() == "lin_s") lin_s = b.value();
  }
  ASSERT_TRUE(lin_s.defined());
  ASSERT_EQ(lin_s.size(1), 4);
  auto pairs = d.pair_index.accessor<int64_t, 2>();
  for (int64_t k = 1; k <= 4; ++k) {
    torch::Tensor mean = torch::zeros_like(d.positions[0]);
    for (int64_t s = 0; s < d.pair_index.size(0); ++s) {
      mean += (d.positions[pairs[s][k]] - d.positions[pairs[s][0]]) / d.std;
    }
    mean /= d.pair_index.size(0);
    const torch::Tensor column = lin_s.select(1, k - 1).view({-1, 3});
    EXPECT_TRUE(torch::allclose(column, mean, 1e-4, 1e-4))
        << k << ": " << (column - mean).abs().max().item<float>();
  }
  // The PCA basis is another one.
  std::unique_ptr<Trainer> pca = MakeTrainer(0, /*ours=*/true);
  for (const auto& b : pca->generator()->named_buffers()) {
    if (b.key() == "lin_s") {
      EXPECT_FALSE(torch::allclose(b.value(), lin_s));
    }
  }
}

TEST(TrainerTest, CheckpointResumesExactly) {
  const std::string path = testing::TempDir() + "/ckpt.pt";
  std::unique_ptr<Trainer> a = MakeTrainer(10);
  ASSERT_TRUE(a->Run(nullptr, nullptr).ok());
  ASSERT_TRUE(a->SaveCheckpoint(path).ok());
  std::unique_ptr<Trainer> b = MakeTrainer(10);
  ASSERT_TRUE(b->LoadCheckpoint(path).ok());
  EXPECT_EQ(b->step(), 10);
  auto pa = a->generator()->parameters(), pb = b->generator()->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i)
    EXPECT_TRUE(torch::equal(pa[i], pb[i]));
  // The batch sampler's state came back too: the next steps draw the same
  // batches and give the same losses, bit for bit.
  for (int i = 0; i < 2; ++i) {
    const LossReport ra = a->Step(), rb = b->Step();
    EXPECT_EQ(ra.g_loss, rb.g_loss) << i;
    EXPECT_EQ(ra.d_loss, rb.d_loss) << i;
  }
  // Corrupt checkpoints are refused with a message.
  ASSERT_TRUE(WriteFileAtomically(path, "not a checkpoint").ok());
  const absl::Status s = b->LoadCheckpoint(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(std::string(s.message()).find("cannot load checkpoint"),
            std::string::npos);
}

TEST(TrainerTest, TruncatedOrDamagedCheckpointIsRefused) {
  const std::string path = testing::TempDir() + "/ckpt-bad.pt";
  std::unique_ptr<Trainer> a = MakeTrainer(2);
  ASSERT_TRUE(a->Run(nullptr, nullptr).ok());
  ASSERT_TRUE(a->SaveCheckpoint(path).ok());
  const absl::StatusOr<std::string> bytes = ReadFileToString(path);
  ASSERT_TRUE(bytes.ok());
  std::unique_ptr<Trainer> b = MakeTrainer(2);
  ASSERT_TRUE(
      WriteFileAtomically(path, bytes->substr(0, bytes->size() - 1)).ok());
  absl::Status s = b->LoadCheckpoint(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  EXPECT_NE(std::string(s.message()).find("truncated"), std::string::npos) << s;
  std::string flipped = *bytes;
  flipped[flipped.size() / 2] ^= 0x55;
  ASSERT_TRUE(WriteFileAtomically(path, flipped).ok());
  s = b->LoadCheckpoint(path);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  EXPECT_NE(std::string(s.message()).find("checksum mismatch"),
            std::string::npos)
      << s;
  EXPECT_EQ(b->step(), 0);  // nothing was read
}

TEST(TrainerTest, TrainedTransferScoresHeldOutTriplets) {
  std::unique_ptr<Trainer> t = MakeTrainer(5);
  ASSERT_TRUE(t->Run(nullptr, nullptr).ok());
  TripletOptions o;
  o.per_expression = 1;
  // Subject 5 is held out; pair it with a training subject for the query.
  const auto triplets = SampleTriplets(Data(), {4, 5}, o);
  const absl::StatusOr<TransferFn> transfer = ServedTransfer(*t);
  ASSERT_TRUE(transfer.ok()) << transfer.status();
  auto s = EvaluateTransfer(Data(), triplets, *transfer);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_GT(s->overall, 0.0);
  EXPECT_TRUE(std::isfinite(s->overall));
  const auto styles = t->ClassStyles(4);
  ASSERT_EQ(styles.size(), 20u);
  EXPECT_EQ(styles[3].size(), 4u);
}

TEST(TrainerTest, PairedLossAndLinearPathTrain) {
  std::unique_ptr<Trainer> t = MakeTrainer(30, /*ours=*/true);
  std::vector<LossReport> logged;
  ASSERT_TRUE(t->Run([&](const LossReport& r,
                         const std::string&) { logged.push_back(r); },
                     nullptr)
                  .ok());
  ASSERT_EQ(logged.size(), 6u);
  for (const LossReport& r : logged) {
    // Every subject has every class here, so every batch has pairs.
    EXPECT_GT(r.pair, 0.0) << r.step;
    EXPECT_TRUE(std::isfinite(r.pair) && std::isfinite(r.g_loss)) << r.step;
  }
  // The linear model is in the generator's state (saved with it), not
  // among what the optimizer trains.
  EXPECT_EQ(t->generator()->named_buffers().size(), 4u);
  EXPECT_GT(t->generator()->named_buffers()["lin_d"].abs().sum().item<float>(),
            0.0f);
  // Before training (step 0) the linear path already reconstructs the
  // training faces better than the paper's network does at its start.
  std::unique_ptr<Trainer> linear = MakeTrainer(1, true),
                           paper = MakeTrainer(1);
  const LossReport a = linear->Step(), b = paper->Step();
  EXPECT_LT(a.rec, 0.5 * b.rec) << a.rec << " vs " << b.rec;

  // The evaluation's transfer is the residual translation: a face moved to
  // its own style is itself; to another subject's expression it moves.
  const Positions& face = Data().samples[0].positions;
  const Positions& other = Data().samples[25].positions;
  const absl::StatusOr<TransferFn> transfer = ServedTransfer(*t);
  ASSERT_TRUE(transfer.ok()) << transfer.status();
  TransferInputs own{&face, &face, &face, 0};
  auto same = (*transfer)(own);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LE((*same - face).cwiseAbs().maxCoeff(), 1e-3);
  TransferInputs moved{&face, &other, &other, 0};
  auto changed = (*transfer)(moved);
  ASSERT_TRUE(changed.ok()) << changed.status();
  EXPECT_GT((*changed - face).cwiseAbs().maxCoeff(), 0.1);
}

TEST(TrainerTest, PresetsAndBadOptions) {
  EXPECT_TRUE(PresetOptions("quick").ok());
  EXPECT_TRUE(PresetOptions("paper").ok());
  const auto d = PresetOptions("default");
  ASSERT_TRUE(d.ok());
  EXPECT_TRUE(d->generator.linear_path);
  EXPECT_GT(d->weights.pair, 0.0);
  EXPECT_FALSE(PresetOptions("paper")->generator.linear_path);
  EXPECT_EQ(PresetOptions("paper")->weights.pair, 0.0);
  EXPECT_EQ(PresetOptions("huge").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(TrainerTest, OverridesReplaceOnlyTheFieldsTheySet) {
  const TrainOptions preset = *PresetOptions("default");
  TrainOptions o = preset;
  ASSERT_TRUE(ApplyOverrides(TrainOverrides(), &o).ok());
  EXPECT_EQ(o.steps, preset.steps);
  EXPECT_EQ(o.lr, preset.lr);
  EXPECT_EQ(o.weights.pair, preset.weights.pair);
  TrainOverrides v;
  v.steps = 0;
  v.content_dim = 8;
  v.residual = false;
  v.laplacian_of_change = true;
  v.class_expression_basis = false;
  v.lr_final_fraction = 1.0;
  ASSERT_TRUE(ApplyOverrides(v, &o).ok());
  EXPECT_EQ(o.steps, 0);
  EXPECT_EQ(o.generator.content_dim, 8);
  EXPECT_FALSE(o.generator.residual);
  EXPECT_TRUE(o.weights.laplacian_of_change);
  EXPECT_FALSE(o.class_expression_basis);
  EXPECT_EQ(o.lr_final_fraction, 1.0);
  EXPECT_EQ(o.batch, preset.batch);
  EXPECT_EQ(o.generator.style_dim, preset.generator.style_dim);
  EXPECT_TRUE(o.generator.linear_path);
  // Values out of a field's range, and identity frames without the linear
  // path, are refused naming the flag; the options are left as they were.
  TrainOverrides bad;
  bad.batch = 0;
  absl::Status s = ApplyOverrides(bad, &o);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("--batch"), std::string::npos) << s;
  EXPECT_EQ(o.batch, preset.batch);
  TrainOverrides frames;
  frames.linear_path = false;  // the default preset has identity frames
  s = ApplyOverrides(frames, &o);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("--identity-frames"),
            std::string::npos)
      << s;
  EXPECT_TRUE(o.generator.linear_path);
}

TEST(TrainerTest, BundleArchitectureKeepsTheGeneratorOptions) {
  const GeneratorOptions g = PresetOptions("default")->generator;
  HierarchyOptions h;
  h.levels = 3;
  h.factor = 5;
  const BundleArchitecture a = ArchitectureFrom(g, h);
  EXPECT_EQ(a.hierarchy_levels, 3);
  EXPECT_EQ(a.hierarchy_factor, 5);
  EXPECT_EQ(a.spiral_length, SpiralOptions().length);
  EXPECT_EQ(a.spiral_dilation, SpiralOptions().dilation);
  const GeneratorOptions back = GeneratorOptionsFrom(a);
  EXPECT_EQ(back.channels, g.channels);
  EXPECT_EQ(back.content_dim, g.content_dim);
  EXPECT_EQ(back.style_dim, g.style_dim);
  EXPECT_EQ(back.hidden, g.hidden);
  EXPECT_EQ(back.mapping, g.mapping);
  EXPECT_EQ(back.linear_path, g.linear_path);
  EXPECT_EQ(back.identity_frames, g.identity_frames);
  EXPECT_EQ(back.identity_frames_level, g.identity_frames_level);
  EXPECT_EQ(back.residual, g.residual);
}

}  // namespace
}  // namespace facetune::trainer
