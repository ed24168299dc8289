#include "trainer/training.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/autograd.h>
#include <torch/nn/functional/activation.h>
#include <torch/serialize.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/nn/face_normalization.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/linear_bases.h"
#include "trainer/run_files.h"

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

constexpr char kCsvHeader[] =
    "step,d_loss,r1,g_loss,rec_mm,cyc_mm,srec,adv,feat,lap_mm,"
    "samples_per_s,eval_transfer_mm,pair_mm\n";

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

// The fields of a LossReport that a window sums, in a fixed order.
std::vector<double*> Sums(LossReport& r) {
  return {&r.d_loss, &r.r1,  &r.g_loss, &r.rec, &r.cyc,
          &r.srec,   &r.adv, &r.feat,   &r.lap, &r.pair};
}

// A string as a uint8 tensor (for an archive), and back.
torch::Tensor BytesTensor(const std::string& s) {
  torch::Tensor t =
      torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
  if (!s.empty()) std::memcpy(t.data_ptr<uint8_t>(), s.data(), s.size());
  return t;
}
std::string TensorBytes(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kUInt8).contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()),
                     static_cast<size_t>(c.numel()));
}

}  // namespace

void LossWindow::Add(const LossReport& r) {
  LossReport in = r;
  const std::vector<double*> add = Sums(in), sum = Sums(sum_);
  for (size_t i = 0; i < sum.size(); ++i) *sum[i] += *add[i];
  ++steps_;
}

LossReport LossWindow::Mean(int64_t step, int64_t batch) const {
  const double secs = Seconds(start_);
  LossReport m = sum_;
  m.step = step;
  const double k = 1.0 / steps_;
  for (double* v : Sums(m)) *v *= k;
  m.samples_per_second = secs > 0 ? steps_ * batch / secs : 0;
  return m;
}

torch::Tensor LossWindow::ToTensor() const {
  LossReport s = sum_;
  std::vector<double> v;
  for (double* x : Sums(s)) v.push_back(*x);
  v.push_back(static_cast<double>(steps_));
  return torch::tensor(v, torch::kFloat64);
}

absl::StatusOr<LossWindow> LossWindow::FromTensor(const torch::Tensor& t) {
  LossWindow w;
  const std::vector<double*> sum = Sums(w.sum_);
  if (t.dim() != 1 || t.size(0) != static_cast<int64_t>(sum.size()) + 1) {
    return absl::InvalidArgumentError("the logging window has the wrong size");
  }
  const torch::Tensor c = t.to(torch::kFloat64).contiguous();
  const double* v = c.data_ptr<double>();
  for (size_t i = 0; i < sum.size(); ++i) *sum[i] = v[i];
  w.steps_ = static_cast<int64_t>(v[sum.size()]);
  return w;
}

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
  CrashPoint("step");  // test hook (trainer/run_files.h)
  LossReport r;
  UpdateGenerator(batch, &r);
  ++step_;
  r.step = step_;
  r.d_loss = d_loss.item<double>();
  r.r1 = r1.item<double>();
  return r;
}

absl::Status Trainer::Run(const ProgressFn& progress, const EvalFn& evaluate) {
  TrainLog csv;
  RETURN_IF_ERROR(csv.Open(options_.csv_path, step_ == 0, kCsvHeader));
  const auto t0 = std::chrono::steady_clock::now();
  const int64_t first = step_;
  try {
    while (step_ < options_.steps) {
      window_.Add(Step());
      const bool last = step_ == options_.steps;
      double eval = -1;
      if (evaluate && (Every(step_, options_.eval_every) || last)) {
        ASSIGN_OR_RETURN(eval, evaluate(*this));
      }
      if (step_ % options_.log_every == 0 || last) {
        const LossReport m = window_.Mean(step_, options_.batch);
        const double eta = Seconds(t0) / static_cast<double>(step_ - first) *
                           static_cast<double>(options_.steps - step_);
        RETURN_IF_ERROR(csv.Append(CsvRow(m, eval)));
        CrashPoint("log");  // test hook
        if (progress) progress(m, ProgressLine(m, options_.steps, eta, eval));
        window_ = LossWindow();
      }
      if (!options_.checkpoint_path.empty() &&
          (Every(step_, options_.checkpoint_every) || last)) {
        // The rows first: a checkpoint never names a step missing from the
        // log.
        RETURN_IF_ERROR(csv.Sync());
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
  std::string bytes;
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
    std::ostringstream rng;
    rng << rng_;
    archive.write("sampler_rng", BytesTensor(rng.str()));
    at::Generator torch_rng = at::detail::getDefaultCPUGenerator();
    {
      std::lock_guard<std::mutex> lock(torch_rng.mutex());
      archive.write("torch_rng", torch_rng.get_state());
    }
    archive.write("log_window", window_.ToTensor());
    std::ostringstream out;
    archive.save_to(out);
    bytes = FrameCheckpoint(out.str());
  } catch (const std::exception& e) {
    return absl::InternalError(
        absl::StrCat("cannot save checkpoint: ", e.what()));
  }
  return WriteDurably(path, bytes, "checkpoint");
}

absl::Status Trainer::LoadCheckpoint(const std::string& path) {
  ASSIGN_OR_RETURN(const std::string bytes, ReadFileToString(path));
  const absl::StatusOr<absl::string_view> body = UnframeCheckpoint(bytes);
  if (!body.ok()) {
    return absl::Status(body.status().code(),
                        absl::StrCat("cannot load checkpoint ", path, ": ",
                                     body.status().message()));
  }
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(body->data(), body->size());
    torch::serialize::InputArchive g, d, og, od;
    archive.read("generator", g);
    archive.read("discriminator", d);
    archive.read("opt_generator", og);
    archive.read("opt_discriminator", od);
    torch::Tensor step, sampler, torch_state, window;
    archive.read("step", step);
    archive.read("sampler_rng", sampler);
    archive.read("torch_rng", torch_state);
    archive.read("log_window", window);
    std::mt19937_64 rng;
    std::istringstream rng_in(TensorBytes(sampler));
    rng_in >> rng;
    if (!rng_in) throw std::runtime_error("unreadable sampler_rng");
    absl::StatusOr<LossWindow> restored = LossWindow::FromTensor(window);
    if (!restored.ok()) throw std::runtime_error(restored.status().ToString());
    g_->load(g);
    d_->load(d);
    opt_g_->load(og);
    opt_d_->load(od);
    at::Generator torch_rng = at::detail::getDefaultCPUGenerator();
    {
      std::lock_guard<std::mutex> lock(torch_rng.mutex());
      torch_rng.set_state(torch_state);
    }
    step_ = step.item<int64_t>();
    rng_ = rng;
    window_ = *std::move(restored);
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot load checkpoint ", path,
                     " (from another architecture or an older "
                     "facetune-train?): ",
                     e.what()));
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
