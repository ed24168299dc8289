#include "trainer/training.h"

#include <torch/autograd.h>
#include <torch/nn/functional/activation.h>
#include <torch/serialize.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/topology/laplacian.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

namespace F = torch::nn::functional;

// The logit of each sample's own class: out [B, classes], labels [B].
torch::Tensor Pick(const torch::Tensor& out, const torch::Tensor& labels) {
  return out.gather(1, labels.view({-1, 1})).squeeze(1);
}

torch::Tensor Avd(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).norm(2, 2).mean();
}

torch::Tensor ToTensor(const Positions& p) {
  return torch::from_blob(const_cast<float*>(p.data()), {p.rows(), 3},
                          torch::kFloat)
      .clone();
}

// What quick and default add to the paper (docs/training.md): codes sized for
// the data's identity space, linear paths initialized from PCA of the
// identities and from the classes' mean offsets (the local expression
// basis; PCA before session 5), the paired transfer loss, and a decaying
// learning rate.
void SetDefaultObjective(TrainOptions& o) {
  o.generator.content_dim = 96;
  o.generator.style_dim = 32;
  o.class_expression_basis = true;
  o.generator.linear_path = true;
  o.generator.identity_frames = true;
  o.generator.identity_frames_level = 1;
  o.generator.residual = true;
  o.weights.pair = 1.0;
  o.lr = 1e-3;
  o.lr_final_fraction = 0.05;
  o.lr_warmup_steps = 200;
}

}  // namespace

absl::StatusOr<TrainOptions> PresetOptions(const std::string& preset) {
  TrainOptions o;
  if (preset == "smoke") {  // CI: seconds, checks the plumbing
    o.generator.channels = {8, 8, 8, 16};
    o.discriminator.channels = {8, 8, 8, 16};
    o.generator.hidden = 32;
    o.generator.mapping = {32, 16};
    o.batch = 4;
    o.steps = 40;
    o.log_every = 5;
    o.eval_triplets = 2;
  } else if (preset == "quick") {
    o.generator.channels = {16, 16, 16, 32};
    o.discriminator.channels = {16, 16, 16, 32};
    o.batch = 8;
    o.steps = 2500;
    o.log_every = 25;
    o.eval_every = 500;
    SetDefaultObjective(o);
  } else if (preset == "default") {
    // The quick network, 5.6x longer: ~75 min at the ~25 samples/s of this
    // 2-core machine (docs/training.md).
    o.generator.channels = {16, 16, 16, 32};
    o.discriminator.channels = {16, 16, 16, 32};
    o.batch = 8;
    o.steps = 14000;
    o.log_every = 50;
    o.eval_every = 1000;
    SetDefaultObjective(o);
  } else if (preset == "paper") {  // the paper's network and objective as is
    o.generator.content_dim = 20;  // the paper's FaceScape sizes: 20 + 5
    o.generator.style_dim = 5;
    o.batch = 8;
    o.steps = 5000;
    o.log_every = 50;
    o.eval_every = 1000;
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown preset \"", preset, "\" (smoke, quick, default, paper)"));
  }
  return o;
}

absl::StatusOr<TrainingData> MakeTrainingData(
    const Dataset& dataset, const std::vector<int>& train_subjects,
    std::shared_ptr<const NetTopology> topology,
    const std::vector<int>& excluded_classes) {
  std::vector<int> idx;
  for (int i : dataset.SamplesOf(train_subjects)) {
    if (std::find(excluded_classes.begin(), excluded_classes.end(),
                  dataset.samples[i].expression) == excluded_classes.end()) {
      idx.push_back(i);
    }
  }
  if (idx.empty()) return absl::InvalidArgumentError("no training samples");
  const int64_t v = dataset.topology.num_vertices();
  if (topology->sizes[0] != v) {
    return absl::InvalidArgumentError("topology does not match the dataset");
  }
  TrainingData d;
  d.topology = std::move(topology);
  d.template_mesh = dataset.topology;
  d.num_classes = static_cast<int64_t>(dataset.expressions.size());
  d.positions = torch::empty({static_cast<int64_t>(idx.size()), v, 3});
  d.labels = torch::empty({static_cast<int64_t>(idx.size())}, torch::kLong);
  d.subjects = torch::empty({static_cast<int64_t>(idx.size())}, torch::kLong);
  d.pair_index = torch::full(
      {static_cast<int64_t>(train_subjects.size()), d.num_classes}, -1, torch::kLong);
  std::unordered_map<int, int64_t> local;
  for (size_t i = 0; i < train_subjects.size(); ++i) {
    local[train_subjects[i]] = static_cast<int64_t>(i);
  }
  auto labels = d.labels.accessor<int64_t, 1>();
  auto subjects = d.subjects.accessor<int64_t, 1>();
  auto pairs = d.pair_index.accessor<int64_t, 2>();
  for (size_t i = 0; i < idx.size(); ++i) {
    const FaceSample& s = dataset.samples[idx[i]];
    const auto k = static_cast<int64_t>(i);
    std::memcpy(d.positions[k].data_ptr<float>(), s.positions.data(),
                sizeof(float) * v * 3);
    labels[k] = s.expression;
    subjects[k] = local.at(s.subject);
    // Sequences (CoMA) hold many frames of a class: keep the first.
    if (pairs[subjects[k]][s.expression] < 0) pairs[subjects[k]][s.expression] = k;
  }
  ASSIGN_OR_RETURN(const VertexStats stats,
                   ComputeVertexStats(dataset, train_subjects));
  d.mean = ToTensor(stats.mean);
  d.std = ToTensor(stats.std);
  ASSIGN_OR_RETURN(const UniformLaplacian lap,
                   UniformLaplacian::Create(dataset.topology));
  ASSIGN_OR_RETURN(d.laplacian, MakeCsr(lap.AsSparseOp()));
  return d;
}

Trainer::Trainer(TrainingData data, TrainOptions options)
    : data_(std::move(data)), options_(std::move(options)), rng_(options_.seed) {}

absl::StatusOr<std::unique_ptr<Trainer>> Trainer::Create(TrainingData data,
                                                         TrainOptions options) {
  if (options.batch < 1 || options.steps < 0) {
    return absl::InvalidArgumentError("batch must be >= 1 and steps >= 0");
  }
  options.discriminator.num_classes = data.num_classes;
  std::unique_ptr<Trainer> t(new Trainer(std::move(data), std::move(options)));
  try {
    torch::manual_seed(t->options_.seed);
    t->g_ = Generator(t->data_.topology, t->options_.generator);
    t->d_ = Discriminator(t->data_.topology, t->options_.discriminator);
    auto adam = [&](torch::nn::Module& m) {
      return std::make_unique<torch::optim::Adam>(
          m.parameters(),
          torch::optim::AdamOptions(t->options_.lr)
              .betas({t->options_.beta1, t->options_.beta2})
              .weight_decay(t->options_.weight_decay));
    };
    t->opt_g_ = adam(*t->g_);
    t->opt_d_ = adam(*t->d_);
    t->pair_class_weight_ =
        PairClassWeights(t->data_, t->options_.weights.pair_class_balance);
    if (t->options_.generator.linear_path) {
      const auto [identity, expression] = t->LinearBases();
      RETURN_IF_ERROR(t->g_->InitLinearPath(identity, expression));
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot build the networks: ", e.what()));
  }
  return t;
}

torch::Tensor PairClassWeights(const TrainingData& data, double p) {
  const int64_t k = data.num_classes;
  if (p == 0 || k < 2) return torch::ones({k});
  torch::NoGradGuard ng;
  auto pairs = data.pair_index.accessor<int64_t, 2>();
  std::vector<double> m(k, 0.0);
  std::vector<int64_t> n(k, 0);
  for (int64_t s = 0; s < data.pair_index.size(0); ++s) {
    if (pairs[s][0] < 0) continue;  // no neutral for this subject
    const torch::Tensor neutral = data.positions[pairs[s][0]];
    for (int64_t c = 1; c < k; ++c) {
      if (pairs[s][c] < 0) continue;
      m[c] +=
          Avd(data.positions[pairs[s][c]].unsqueeze(0), neutral.unsqueeze(0))
              .item<double>();
      ++n[c];
    }
  }
  double mean = 0;
  int64_t classes = 0;
  for (int64_t c = 1; c < k; ++c) {
    if (n[c] == 0) continue;
    m[c] /= n[c];
    mean += m[c];
    ++classes;
  }
  if (classes == 0) return torch::ones({k});
  mean /= classes;
  std::vector<float> w(k, 1.0f);
  double total = 0;
  for (int64_t c = 0; c < k; ++c) {
    const double mc = (c == 0 || n[c] == 0 || m[c] <= 0) ? mean : m[c];
    w[c] = static_cast<float>(std::pow(mc / mean, -p));
    total += w[c];
  }
  for (float& x : w) x = static_cast<float>(x * k / total);
  return torch::tensor(w);
}

namespace {
// The first k principal modes of the rows of x [n, d], each scaled to its
// standard deviation (so that the codes of the data are ~ N(0, 1), as the
// spiral networks beside them expect): [min(k, n - 1), d].
torch::Tensor Modes(const torch::Tensor& x, int64_t k, bool centre) {
  const torch::Tensor y = centre ? x - x.mean(0, /*keepdim=*/true) : x;
  const auto [u, s, vh] = torch::linalg_svd(y, /*full_matrices=*/false);
  k = std::min<int64_t>({k, vh.size(0), x.size(0) - 1});
  k = std::max<int64_t>(k, 0);
  const torch::Tensor sd = s.narrow(0, 0, k) / std::sqrt(static_cast<double>(x.size(0)));
  return (vh.narrow(0, 0, k) * sd.unsqueeze(1)).contiguous();
}
}  // namespace

std::pair<torch::Tensor, torch::Tensor> Trainer::LinearBases() const {
  torch::NoGradGuard ng;
  const torch::Tensor all = Normalize(data_.positions).flatten(1);  // [N, 3V]
  // Identities: each subject's neutral when the data has them, else all.
  const torch::Tensor neutral = data_.pair_index.select(1, 0);  // [S]
  const bool has_neutral =
      neutral.size(0) >= 2 && neutral.min().item<int64_t>() >= 0;
  const torch::Tensor identity =
      Modes(has_neutral ? all.index_select(0, neutral) : all,
            options_.generator.content_dim, /*centre=*/true);
  // Expressions: offsets from the subject's neutral (or from the mean), at
  // most 1024 of them (a fixed stride), without their identity component.
  torch::Tensor base = has_neutral
      ? all.index_select(0, neutral.index_select(0, data_.subjects))
      : all.mean(0, /*keepdim=*/true).expand_as(all);
  const int64_t n = all.size(0), stride = std::max<int64_t>(1, n / 1024);
  const torch::Tensor rows = torch::arange(0, n, stride);
  torch::Tensor offsets = (all - base).index_select(0, rows);
  if (has_neutral) {
    // Drop the subjects' neutrals themselves (zero rows).
    offsets = offsets.index_select(
        0, (data_.labels.index_select(0, rows) != 0).nonzero().view({-1}));
  }
  const int64_t style_dim = options_.generator.style_dim;
  if (options_.class_expression_basis && has_neutral) {
    std::vector<torch::Tensor> means;  // [3V] each
    for (int64_t k = 1; k < data_.num_classes &&
                        static_cast<int64_t>(means.size()) < style_dim;
         ++k) {
      const torch::Tensor idx = (data_.labels == k).nonzero().view({-1});
      if (idx.size(0) == 0) continue;
      const torch::Tensor own = neutral.index_select(
          0, data_.subjects.index_select(0, idx));
      means.push_back(
          (all.index_select(0, idx) - all.index_select(0, own)).mean(0));
    }
    const torch::Tensor cm = torch::stack(means);  // [k, 3V]
    // What the class means leave of the offsets (least squares), for the
    // remaining dimensions.
    const torch::Tensor coef = torch::linalg_solve(
        cm.matmul(cm.t()), cm.matmul(offsets.t()));  // [k, n]
    const torch::Tensor rest = offsets - coef.t().matmul(cm);
    const int64_t left = style_dim - cm.size(0);
    if (left <= 0) return {identity, cm.contiguous()};
    return {identity, torch::cat({cm, Modes(rest, left, /*centre=*/false)})};
  }
  // Offsets are not centred: their mean is part of every expression.
  return {identity, Modes(offsets, style_dim, /*centre=*/false)};
}

torch::Tensor Trainer::Normalize(const torch::Tensor& mm) const {
  return (mm - data_.mean) / data_.std;
}
torch::Tensor Trainer::Denormalize(const torch::Tensor& n) const {
  return n * data_.std + data_.mean;
}

void Trainer::ScheduleLearningRate() {
  const double f = options_.lr_final_fraction;
  const int64_t warmup = options_.lr_warmup_steps;
  if ((f == 1.0 && warmup <= 0) || options_.steps <= 0) return;
  const double t = std::min(1.0, static_cast<double>(step_) / options_.steps);
  double lr = options_.lr * (f + (1 - f) * 0.5 * (1 + std::cos(M_PI * t)));
  if (step_ < warmup) lr *= static_cast<double>(step_ + 1) / (warmup + 1);
  for (torch::optim::Adam* opt : {opt_g_.get(), opt_d_.get()}) {
    for (auto& group : opt->param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }
  }
}

LossReport Trainer::Step() {
  ScheduleLearningRate();
  const int64_t n = data_.positions.size(0), b = options_.batch;
  std::uniform_int_distribution<int64_t> pick(0, n - 1);
  std::vector<int64_t> ci(b), si(b);
  for (int64_t i = 0; i < b; ++i) ci[i] = pick(rng_);
  for (int64_t i = 0; i < b; ++i) si[i] = pick(rng_);  // unpaired
  const torch::Tensor ct = torch::tensor(ci), st = torch::tensor(si);
  const torch::Tensor x_mm = data_.positions.index_select(0, ct);
  const torch::Tensor s_mm = data_.positions.index_select(0, st);
  const torch::Tensor lx = data_.labels.index_select(0, ct);
  const torch::Tensor ls = data_.labels.index_select(0, st);
  const torch::Tensor x = Normalize(x_mm), s = Normalize(s_mm);
  const LossWeights& w = options_.weights;
  LossReport r;

  // Discriminator: real style samples vs translations, target class only,
  // with the R1 penalty on the real ones.
  opt_d_->zero_grad();
  torch::Tensor xt_fixed;
  {
    torch::NoGradGuard ng;
    xt_fixed = g_->decode(g_->content(x), g_->style(s));
  }
  const torch::Tensor s_req = s.detach().requires_grad_(true);
  const torch::Tensor real = Pick(d_(s_req).first, ls);
  const torch::Tensor fake = Pick(d_(xt_fixed).first, ls);
  const torch::Tensor grad = torch::autograd::grad({real.sum()}, {s_req},
                                                   /*grad_outputs=*/{},
                                                   /*retain_graph=*/true,
                                                   /*create_graph=*/true)[0];
  const torch::Tensor r1 = grad.pow(2).flatten(1).sum(1).mean();
  const torch::Tensor d_loss =
      F::softplus(-real).mean() + F::softplus(fake).mean() + w.r1 * r1;
  d_loss.backward();
  opt_d_->step();

  // Generator.
  opt_g_->zero_grad();
  const torch::Tensor cx = g_->content(x), sx = g_->style(x), ss = g_->style(s);
  const torch::Tensor xr = g_->decode(cx, sx);
  const torch::Tensor xt = g_->decode(cx, ss);
  const torch::Tensor xc = g_->decode(g_->content(xt), sx);
  const torch::Tensor xr_mm = Denormalize(xr), xt_mm = Denormalize(xt),
                      xc_mm = Denormalize(xc);
  const torch::Tensor l_rec = Avd(xr_mm, x_mm);
  const torch::Tensor l_cyc = Avd(xc_mm, x_mm);
  const torch::Tensor l_srec = (g_->style(xt) - ss).abs().mean();
  auto [ot, ft] = d_(xt);
  auto [orr, fr] = d_(xr);
  torch::Tensor fx, fs;  // feature-matching targets: constants, no graph
  {
    torch::NoGradGuard ng;
    fx = d_(x).second;
    fs = d_(s).second;
  }
  const torch::Tensor l_adv =
      F::softplus(-Pick(ot, ls)).mean() + F::softplus(-Pick(orr, lx)).mean();
  const torch::Tensor l_feat = (fr - fx).abs().mean() + (ft - fs).abs().mean();
  const torch::Tensor lap_in = !w.laplacian_of_change        ? xt_mm
                               : options_.generator.residual ? xt_mm - xr_mm
                                                             : xt_mm - x_mm;
  const torch::Tensor l_lap =
      CsrApply(lap_in, *data_.laplacian).norm(2, 2).mean();
  torch::Tensor g_loss = w.rec * l_rec + w.cyc * l_cyc + w.srec * l_srec +
                         w.adv * l_adv + w.feat * l_feat + w.laplacian * l_lap;
  if (w.pair > 0) {
    // The content subject's own mesh of the style sample's class.
    const torch::Tensor target = data_.pair_index.index(
        {data_.subjects.index_select(0, ct), ls});  // [B], -1 if absent
    const torch::Tensor have = (target >= 0).nonzero().view({-1});
    if (have.size(0) > 0) {
      const torch::Tensor truth =
          data_.positions.index_select(0, target.index_select(0, have));
      // Residual translation: x + G(c, s) - G(c, s_x), the reconstruction
      // being G(c, s_x).
      const torch::Tensor out =
          options_.generator.residual ? x_mm + xt_mm - xr_mm : xt_mm;
      const torch::Tensor avd =
          (out.index_select(0, have) - truth).norm(2, 2).mean(1);  // [B']
      const torch::Tensor l_pair =
          (avd * pair_class_weight_.index_select(0, ls.index_select(0, have)))
              .mean();
      g_loss = g_loss + w.pair * l_pair;
      r.pair = avd.mean().item<double>();  // unweighted mm, for the log
    }
  }
  g_loss.backward();
  opt_g_->step();
  ++step_;

  r.step = step_;
  r.d_loss = d_loss.item<double>();
  r.r1 = r1.item<double>();
  r.rec = l_rec.item<double>();
  r.cyc = l_cyc.item<double>();
  r.srec = l_srec.item<double>();
  r.adv = l_adv.item<double>();
  r.feat = l_feat.item<double>();
  r.lap = l_lap.item<double>();
  r.g_loss = g_loss.item<double>();
  return r;
}

absl::Status Trainer::Run(const ProgressFn& progress, const EvalFn& evaluate) {
  std::ofstream csv;
  if (!options_.csv_path.empty()) {
    const bool fresh = step_ == 0;
    csv.open(options_.csv_path, fresh ? std::ios::trunc : std::ios::app);
    if (!csv) return absl::PermissionDeniedError("cannot write " + options_.csv_path);
    if (fresh) {
      csv << "step,d_loss,r1,g_loss,rec_mm,cyc_mm,srec,adv,feat,lap_mm,"
             "samples_per_s,eval_transfer_mm,pair_mm\n";
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t first = step_;
  LossReport sum;
  int64_t window = 0;
  auto window_start = std::chrono::steady_clock::now();
  try {
    while (step_ < options_.steps) {
      const LossReport r = Step();
      sum.d_loss += r.d_loss;
      sum.r1 += r.r1;
      sum.g_loss += r.g_loss;
      sum.rec += r.rec;
      sum.cyc += r.cyc;
      sum.srec += r.srec;
      sum.adv += r.adv;
      sum.feat += r.feat;
      sum.lap += r.lap;
      sum.pair += r.pair;
      ++window;
      const bool last = step_ == options_.steps;
      double eval = -1;
      if (evaluate && ((options_.eval_every > 0 && step_ % options_.eval_every == 0) ||
                       last)) {
        ASSIGN_OR_RETURN(eval, evaluate(*this));
      }
      if (step_ % options_.log_every == 0 || last) {
        const double secs = std::chrono::duration<double>(
                                std::chrono::steady_clock::now() - window_start)
                                .count();
        LossReport m;
        m.step = step_;
        const double k = 1.0 / window;
        m.d_loss = sum.d_loss * k;
        m.r1 = sum.r1 * k;
        m.g_loss = sum.g_loss * k;
        m.rec = sum.rec * k;
        m.cyc = sum.cyc * k;
        m.srec = sum.srec * k;
        m.adv = sum.adv * k;
        m.feat = sum.feat * k;
        m.lap = sum.lap * k;
        m.pair = sum.pair * k;
        m.samples_per_second = secs > 0 ? window * options_.batch / secs : 0;
        const double elapsed = std::chrono::duration<double>(
                                   std::chrono::steady_clock::now() - t0)
                                   .count();
        const double eta =
            elapsed / static_cast<double>(step_ - first) *
            static_cast<double>(options_.steps - step_);
        if (csv) {
          csv << absl::StrFormat("%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.2f,%s,%.5f\n",
                                 m.step, m.d_loss, m.r1, m.g_loss, m.rec, m.cyc,
                                 m.srec, m.adv, m.feat, m.lap, m.samples_per_second,
                                 eval >= 0 ? absl::StrFormat("%.4f", eval) : "",
                                 m.pair);
          csv.flush();
        }
        if (progress) {
          progress(m, absl::StrFormat(
                          "step %d/%d  rec %.3f mm  cyc %.3f mm  pair %.3f mm  D %.3f  "
                          "%.1f samples/s  ETA %.0f s%s",
                          m.step, options_.steps, m.rec, m.cyc, m.pair, m.d_loss,
                          m.samples_per_second, eta,
                          eval >= 0 ? absl::StrFormat("  E_transfer %.3f mm", eval)
                                    : ""));
        }
        sum = LossReport();
        window = 0;
        window_start = std::chrono::steady_clock::now();
      }
      if (!options_.checkpoint_path.empty() &&
          ((options_.checkpoint_every > 0 && step_ % options_.checkpoint_every == 0) ||
           last)) {
        RETURN_IF_ERROR(SaveCheckpoint(options_.checkpoint_path));
      }
    }
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("training failed at step ", step_, ": ", e.what()));
  }
  return absl::OkStatus();
}

absl::Status Trainer::SaveCheckpoint(const std::string& path) {
  try {
    torch::serialize::OutputArchive archive;
    torch::serialize::OutputArchive g, d, og, od;
    g_->save(g);
    d_->save(d);
    opt_g_->save(og);
    opt_d_->save(od);
    archive.write("generator", g);
    archive.write("discriminator", d);
    archive.write("opt_generator", og);
    archive.write("opt_discriminator", od);
    archive.write("step", torch::tensor(step_));
    std::ostringstream out;
    archive.save_to(out);
    return WriteFileAtomically(path, out.str());
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("cannot save checkpoint: ", e.what()));
  }
}

absl::Status Trainer::LoadCheckpoint(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string bytes, ReadFileToString(path));
  try {
    torch::serialize::InputArchive archive;
    std::istringstream in(bytes);
    archive.load_from(in);
    torch::serialize::InputArchive g, d, og, od;
    archive.read("generator", g);
    archive.read("discriminator", d);
    archive.read("opt_generator", og);
    archive.read("opt_discriminator", od);
    g_->load(g);
    d_->load(d);
    opt_g_->load(og);
    opt_d_->load(od);
    torch::Tensor step;
    archive.read("step", step);
    step_ = step.item<int64_t>();
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cannot load checkpoint ", path,
        " (corrupt, or from another architecture): ", e.what()));
  }
  return absl::OkStatus();
}

TransferFn Trainer::TransferFunction() {
  return [this](const TransferInputs& in) -> absl::StatusOr<Positions> {
    torch::NoGradGuard ng;
    g_->eval();
    const torch::Tensor c_mm = ToTensor(*in.content_neutral).unsqueeze(0);
    const torch::Tensor c = Normalize(c_mm);
    const torch::Tensor s = Normalize(ToTensor(*in.style_face)).unsqueeze(0);
    const torch::Tensor code = g_->content(c);
    torch::Tensor y;
    if (options_.generator.residual) {  // as FaceModel: x + G(c, s) - G(c, s_x)
      y = c_mm +
          g_->decode_change(code, g_->style(s), g_->style(c)) * data_.std;
    } else {
      y = Denormalize(g_->decode(code, g_->style(s)));
    }
    y = y.squeeze(0).contiguous();
    g_->train();
    Positions out(y.size(0), 3);
    std::memcpy(out.data(), y.data_ptr<float>(), sizeof(float) * out.size());
    return out;
  };
}

std::vector<std::vector<float>> Trainer::ClassStyles(int64_t max_per_class) {
  torch::NoGradGuard ng;
  g_->eval();
  std::vector<std::vector<float>> out;
  for (int64_t c = 0; c < data_.num_classes; ++c) {
    torch::Tensor idx = (data_.labels == c).nonzero().view({-1});
    if (idx.size(0) > max_per_class) idx = idx.slice(0, 0, max_per_class);
    std::vector<float> code(static_cast<size_t>(options_.generator.style_dim), 0.0f);
    if (idx.size(0) > 0) {
      torch::Tensor sum = torch::zeros({options_.generator.style_dim});
      for (int64_t i = 0; i < idx.size(0); i += 16) {
        const torch::Tensor chunk = idx.slice(0, i, std::min(i + 16, idx.size(0)));
        sum += g_->style(Normalize(data_.positions.index_select(0, chunk))).sum(0);
      }
      const torch::Tensor mean = (sum / idx.size(0)).contiguous();
      std::memcpy(code.data(), mean.data_ptr<float>(), sizeof(float) * code.size());
    }
    out.push_back(std::move(code));
  }
  g_->train();
  return out;
}

}  // namespace facetune
