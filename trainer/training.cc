#include "trainer/training.h"

#include <torch/autograd.h>
#include <torch/nn/functional/activation.h>
#include <torch/serialize.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/nn/face_normalization.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/linear_bases.h"

namespace facetune::trainer {
namespace {

namespace F = torch::nn::functional;

// The logit of each sample's own class: out [B, classes], labels [B].
torch::Tensor Pick(const torch::Tensor& out, const torch::Tensor& labels) {
  return out.gather(1, labels.view({-1, 1})).squeeze(1);
}

torch::Tensor Avd(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).norm(2, 2).mean();
}

// The translation of content faces x (mm) to the style samples' styles
// from the generator's reconstruction xr = G(c, s_x) and translation
// xt = G(c, s): with residual translation x + G(c, s) - G(c, s_x), else
// G(c, s). The same translation as FaceModel's at inference
// (core/model/model_tensors.cc, Translate), which computes it as
// x + decode_change(c, s, s_x) * std (core/nn/face_normalization.h); here it
// is written from the two decoded meshes, which the step needs for its other
// losses anyway, so that no third decoder pass runs.
torch::Tensor TranslateFromDecoded(bool residual, const torch::Tensor& x_mm,
                                   const torch::Tensor& xt_mm,
                                   const torch::Tensor& xr_mm) {
  return residual ? x_mm + xt_mm - xr_mm : xt_mm;
}

// The translation's displacement from the content face x:
// G(c, s) - G(c, s_x) with residual translation, else G(c, s) - x.
torch::Tensor ChangeFromDecoded(bool residual, const torch::Tensor& x_mm,
                                const torch::Tensor& xt_mm,
                                const torch::Tensor& xr_mm) {
  return residual ? xt_mm - xr_mm : xt_mm - x_mm;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

// The losses summed over the steps of one logging window.
class LossWindow {
 public:
  void Add(const LossReport& r) {
    sum_.d_loss += r.d_loss;
    sum_.r1 += r.r1;
    sum_.g_loss += r.g_loss;
    sum_.rec += r.rec;
    sum_.cyc += r.cyc;
    sum_.srec += r.srec;
    sum_.adv += r.adv;
    sum_.feat += r.feat;
    sum_.lap += r.lap;
    sum_.pair += r.pair;
    ++steps_;
  }
  // The window's mean losses at `step` and its samples per second.
  LossReport Mean(int64_t step, int64_t batch) const {
    const double secs = Seconds(start_);
    LossReport m;
    m.step = step;
    const double k = 1.0 / steps_;
    m.d_loss = sum_.d_loss * k;
    m.r1 = sum_.r1 * k;
    m.g_loss = sum_.g_loss * k;
    m.rec = sum_.rec * k;
    m.cyc = sum_.cyc * k;
    m.srec = sum_.srec * k;
    m.adv = sum_.adv * k;
    m.feat = sum_.feat * k;
    m.lap = sum_.lap * k;
    m.pair = sum_.pair * k;
    m.samples_per_second = secs > 0 ? steps_ * batch / secs : 0;
    return m;
  }

 private:
  LossReport sum_;
  int64_t steps_ = 0;
  std::chrono::steady_clock::time_point start_ =
      std::chrono::steady_clock::now();
};

// The training log (train.csv): truncated and headed for a fresh run,
// appended to when resuming; not opened for an empty path.
absl::Status OpenCsv(const std::string& path, bool fresh, std::ofstream* csv) {
  if (path.empty()) return absl::OkStatus();
  csv->open(path, fresh ? std::ios::trunc : std::ios::app);
  if (!*csv) return absl::PermissionDeniedError("cannot write " + path);
  if (fresh) {
    *csv << "step,d_loss,r1,g_loss,rec_mm,cyc_mm,srec,adv,feat,lap_mm,"
            "samples_per_s,eval_transfer_mm,pair_mm\n";
  }
  return absl::OkStatus();
}

// One train.csv row; `eval` < 0: no evaluation at this step.
std::string CsvRow(const LossReport& m, double eval) {
  return absl::StrFormat(
      "%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.2f,%s,%.5f\n", m.step,
      m.d_loss, m.r1, m.g_loss, m.rec, m.cyc, m.srec, m.adv, m.feat, m.lap,
      m.samples_per_second, eval >= 0 ? absl::StrFormat("%.4f", eval) : "",
      m.pair);
}

// The progress line of a logged window; `eval` < 0: no evaluation.
std::string ProgressLine(const LossReport& m, int64_t steps, double eta,
                         double eval) {
  return absl::StrFormat(
      "step %d/%d  rec %.3f mm  cyc %.3f mm  pair %.3f mm  D %.3f  "
      "%.1f samples/s  ETA %.0f s%s",
      m.step, steps, m.rec, m.cyc, m.pair, m.d_loss, m.samples_per_second, eta,
      eval >= 0 ? absl::StrFormat("  E_transfer %.3f mm", eval) : "");
}

// Whether `step` is a multiple of a positive `every`.
bool Every(int64_t step, int64_t every) {
  return every > 0 && step % every == 0;
}

}  // namespace

struct Trainer::Batch {
  torch::Tensor content_index;  // [B] int64: the content samples
  torch::Tensor x_mm, s_mm;     // [B, V, 3] content and style samples, mm
  torch::Tensor lx, ls;         // [B] int64: their classes
  torch::Tensor x, s;           // x_mm and s_mm normalized
};

Trainer::Trainer(TrainingData data, TrainOptions options)
    : data_(std::move(data)),
      options_(std::move(options)),
      rng_(options_.seed) {}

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
          m.parameters(), torch::optim::AdamOptions(t->options_.lr)
                              .betas({t->options_.beta1, t->options_.beta2})
                              .weight_decay(t->options_.weight_decay));
    };
    t->opt_g_ = adam(*t->g_);
    t->opt_d_ = adam(*t->d_);
    t->pair_class_weight_ =
        PairClassWeights(t->data_, t->options_.weights.pair_class_balance);
    if (t->options_.generator.linear_path) {
      const auto [identity, expression] = LinearBases(t->data_, t->options_);
      RETURN_IF_ERROR(t->g_->InitLinearPath(identity, expression));
    }
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot build the networks: ", e.what()));
  }
  return t;
}

torch::Tensor Trainer::Normalize(const torch::Tensor& mm) const {
  return NormalizeFaces(mm, data_.mean, data_.std);
}
torch::Tensor Trainer::Denormalize(const torch::Tensor& n) const {
  return DenormalizeFaces(n, data_.mean, data_.std);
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

Trainer::Batch Trainer::SampleBatch() {
  const int64_t n = data_.positions.size(0), b = options_.batch;
  std::uniform_int_distribution<int64_t> pick(0, n - 1);
  std::vector<int64_t> ci(b), si(b);
  for (int64_t i = 0; i < b; ++i) ci[i] = pick(rng_);
  for (int64_t i = 0; i < b; ++i) si[i] = pick(rng_);  // unpaired
  const torch::Tensor ct = torch::tensor(ci), st = torch::tensor(si);
  Batch batch;
  batch.content_index = ct;
  batch.x_mm = data_.positions.index_select(0, ct);
  batch.s_mm = data_.positions.index_select(0, st);
  batch.lx = data_.labels.index_select(0, ct);
  batch.ls = data_.labels.index_select(0, st);
  batch.x = Normalize(batch.x_mm);
  batch.s = Normalize(batch.s_mm);
  return batch;
}

// Discriminator: real style samples vs translations, target class only,
// with the R1 penalty on the real ones.
std::pair<torch::Tensor, torch::Tensor> Trainer::UpdateDiscriminator(
    const Batch& batch) {
  const torch::Tensor& x = batch.x;
  const torch::Tensor& s = batch.s;
  const torch::Tensor& ls = batch.ls;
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
  const torch::Tensor d_loss = F::softplus(-real).mean() +
                               F::softplus(fake).mean() +
                               options_.weights.r1 * r1;
  d_loss.backward();
  opt_d_->step();
  return {d_loss, r1};
}

void Trainer::UpdateGenerator(const Batch& batch, LossReport* r) {
  const torch::Tensor& x_mm = batch.x_mm;
  const torch::Tensor& x = batch.x;
  const torch::Tensor& s = batch.s;
  const torch::Tensor& ls = batch.ls;
  const LossWeights& w = options_.weights;
  const bool residual = options_.generator.residual;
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
  const torch::Tensor l_adv = F::softplus(-Pick(ot, ls)).mean() +
                              F::softplus(-Pick(orr, batch.lx)).mean();
  const torch::Tensor l_feat = (fr - fx).abs().mean() + (ft - fs).abs().mean();
  const torch::Tensor lap_in =
      w.laplacian_of_change ? ChangeFromDecoded(residual, x_mm, xt_mm, xr_mm)
                            : xt_mm;
  const torch::Tensor l_lap =
      CsrApply(lap_in, *data_.laplacian).norm(2, 2).mean();
  torch::Tensor g_loss = w.rec * l_rec + w.cyc * l_cyc + w.srec * l_srec +
                         w.adv * l_adv + w.feat * l_feat + w.laplacian * l_lap;
  if (w.pair > 0) {
    // The content subject's own mesh of the style sample's class.
    const torch::Tensor target = data_.pair_index.index(
        {data_.subjects.index_select(0, batch.content_index), ls});  // [B]
    const torch::Tensor have = (target >= 0).nonzero().view({-1});   // -1: none
    if (have.size(0) > 0) {
      const torch::Tensor truth =
          data_.positions.index_select(0, target.index_select(0, have));
      const torch::Tensor out =
          TranslateFromDecoded(residual, x_mm, xt_mm, xr_mm);
      const torch::Tensor avd =
          (out.index_select(0, have) - truth).norm(2, 2).mean(1);  // [B']
      const torch::Tensor l_pair =
          (avd * pair_class_weight_.index_select(0, ls.index_select(0, have)))
              .mean();
      g_loss = g_loss + w.pair * l_pair;
      r->pair = avd.mean().item<double>();  // unweighted mm, for the log
    }
  }
  g_loss.backward();
  opt_g_->step();
  r->rec = l_rec.item<double>();
  r->cyc = l_cyc.item<double>();
  r->srec = l_srec.item<double>();
  r->adv = l_adv.item<double>();
  r->feat = l_feat.item<double>();
  r->lap = l_lap.item<double>();
  r->g_loss = g_loss.item<double>();
}

LossReport Trainer::Step() {
  ScheduleLearningRate();
  const Batch batch = SampleBatch();
  const auto [d_loss, r1] = UpdateDiscriminator(batch);
  LossReport r;
  UpdateGenerator(batch, &r);
  ++step_;
  r.step = step_;
  r.d_loss = d_loss.item<double>();
  r.r1 = r1.item<double>();
  return r;
}

absl::Status Trainer::Run(const ProgressFn& progress, const EvalFn& evaluate) {
  std::ofstream csv;
  RETURN_IF_ERROR(OpenCsv(options_.csv_path, step_ == 0, &csv));
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t first = step_;
  LossWindow window;
  try {
    while (step_ < options_.steps) {
      window.Add(Step());
      const bool last = step_ == options_.steps;
      double eval = -1;
      if (evaluate && (Every(step_, options_.eval_every) || last)) {
        ASSIGN_OR_RETURN(eval, evaluate(*this));
      }
      if (step_ % options_.log_every == 0 || last) {
        const LossReport m = window.Mean(step_, options_.batch);
        const double eta = Seconds(t0) / static_cast<double>(step_ - first) *
                           static_cast<double>(options_.steps - step_);
        if (csv) {
          csv << CsvRow(m, eval);
          csv.flush();
        }
        if (progress) progress(m, ProgressLine(m, options_.steps, eta, eval));
        window = LossWindow();
      }
      if (!options_.checkpoint_path.empty() &&
          (Every(step_, options_.checkpoint_every) || last)) {
        RETURN_IF_ERROR(SaveCheckpoint(options_.checkpoint_path));
      }
    }
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("training failed at step ", step_, ": ", e.what()));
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
    return absl::InternalError(
        absl::StrCat("cannot save checkpoint: ", e.what()));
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
    return absl::InvalidArgumentError(
        absl::StrCat("cannot load checkpoint ", path,
                     " (corrupt, or from another architecture): ", e.what()));
  }
  return absl::OkStatus();
}

std::vector<std::vector<float>> Trainer::ClassStyles(int64_t max_per_class) {
  torch::NoGradGuard ng;
  g_->eval();
  std::vector<std::vector<float>> out;
  for (int64_t c = 0; c < data_.num_classes; ++c) {
    torch::Tensor idx = (data_.labels == c).nonzero().view({-1});
    if (idx.size(0) > max_per_class) idx = idx.slice(0, 0, max_per_class);
    std::vector<float> code(static_cast<size_t>(options_.generator.style_dim),
                            0.0f);
    if (idx.size(0) > 0) {
      torch::Tensor sum = torch::zeros({options_.generator.style_dim});
      for (int64_t i = 0; i < idx.size(0); i += 16) {
        const torch::Tensor chunk =
            idx.slice(0, i, std::min(i + 16, idx.size(0)));
        sum +=
            g_->style(Normalize(data_.positions.index_select(0, chunk))).sum(0);
      }
      const torch::Tensor mean = (sum / idx.size(0)).contiguous();
      std::memcpy(code.data(), mean.data_ptr<float>(),
                  sizeof(float) * code.size());
    }
    out.push_back(std::move(code));
  }
  g_->train();
  return out;
}

}  // namespace facetune::trainer
