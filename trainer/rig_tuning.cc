#include "trainer/rig_tuning.h"

#include <torch/torch.h>

#include <algorithm>
#include <random>
#include <sstream>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/model/generator_loading.h"
#include "core/nn/face_normalization.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

// [V, 3] positions as a [1, V, 3] float32 tensor (a copy).
torch::Tensor FaceTensor(const Positions& p) {
  return torch::from_blob(const_cast<float*>(p.data()), {1, p.rows(), 3},
                          torch::kFloat)
      .clone();
}

// The training subjects' neutrals and their every class sample, in mm:
// neutral [S, V, 3], target [S, K, V, 3] (x_ik - n_i) and has [S, K] bool
// (whether the dataset holds (i, k)).
struct RigTargets {
  torch::Tensor neutral, change, has;
};

absl::StatusOr<RigTargets> CollectTargets(const Dataset& ds,
                                          const std::vector<int>& subjects,
                                          int neutral_class) {
  const int64_t k = static_cast<int64_t>(ds.expressions.size());
  std::vector<torch::Tensor> neutral, change, has;
  for (int subject : subjects) {
    const int n = ds.Find(subject, neutral_class);
    if (n < 0) continue;
    const torch::Tensor base = FaceTensor(ds.samples[n].positions);
    std::vector<torch::Tensor> rows;
    std::vector<uint8_t> held;
    for (int64_t c = 0; c < k; ++c) {
      const int i = ds.Find(subject, static_cast<int>(c));
      held.push_back(i >= 0);
      rows.push_back(i >= 0 ? FaceTensor(ds.samples[i].positions) - base
                            : torch::zeros_like(base));
    }
    neutral.push_back(base);
    change.push_back(torch::cat(rows, 0).unsqueeze(0));
    has.push_back(torch::tensor(std::vector<int64_t>(held.begin(), held.end()))
                      .to(torch::kBool)
                      .unsqueeze(0));
  }
  if (neutral.empty()) {
    return absl::FailedPreconditionError(
        "no training subject has a neutral sample");
  }
  return RigTargets{torch::cat(neutral, 0), torch::cat(change, 0),
                    torch::cat(has, 0)};
}

bool IsDecoderParameter(const std::string& name) {
  for (const char* p : {"res_d", "fc_d", "dec", "out", "map", "frames"}) {
    if (absl::StartsWith(name, p)) return true;
  }
  return false;
}

absl::Status CheckOptions(const RigTuningOptions& o) {
  if (o.steps < 1 || o.subjects_per_step < 1 || o.codes_lr < 0 ||
      o.decoder_lr < 0 || !(o.codes_lr > 0 || o.decoder_lr > 0) ||
      o.support_mm < 0 || o.transfer_weight < 0 || o.threads < 1) {
    return absl::InvalidArgumentError(
        "rig tuning needs steps >= 1, subjects per step >= 1, a positive "
        "codes or decoder learning rate, support >= 0, a transfer weight >= "
        "0 and threads >= 1");
  }
  return absl::OkStatus();
}

// Mean over the batch of each shape's mean vertex distance (mm) on its
// support (every vertex for a shape that moves none, the neutral).
torch::Tensor SupportLoss(const torch::Tensor& predicted,
                          const torch::Tensor& target, double support_mm) {
  const torch::Tensor moved = target.norm(2, -1);  // [B, V]
  torch::Tensor mask = (moved > support_mm).to(torch::kFloat);
  const torch::Tensor count = mask.sum(-1, /*keepdim=*/true);
  mask = torch::where(count > 0, mask, torch::ones_like(mask));
  const torch::Tensor distance =
      ((predicted - target).pow(2).sum(-1) + 1e-12).sqrt();
  return ((distance * mask).sum(-1) / mask.sum(-1)).mean();
}

// The frozen inputs of tuning and what it tunes.
struct Tuning {
  Generator g{nullptr};
  bool residual = true;   // GeneratorOptions::residual
  torch::Tensor mean;     // [1, V, 3] mm
  torch::Tensor std;      // [1, V, 3] mm
  torch::Tensor content;  // [S, content] of the neutrals
  torch::Tensor own;      // [S, style] of the neutrals
  torch::Tensor styles;   // [S, K, style] of every sample (transfer term)
  torch::Tensor codes;    // [K, style], tuned
  RigTargets t;
};

// The loss of subjects `idx` [B] int64 each put in every class it holds:
// with the class codes (the rig) when `partner` is undefined, else with
// the style of partner[b]'s sample of that class (Transfer from a mesh;
// pairs where both are held).
torch::Tensor BatchLoss(Tuning& u, const torch::Tensor& idx,
                        const torch::Tensor& partner, double support_mm) {
  const int64_t classes = u.t.change.size(1);
  const int64_t b = idx.size(0);
  torch::Tensor held = u.t.has.index_select(0, idx);
  if (partner.defined()) held = held & u.t.has.index_select(0, partner);
  const torch::Tensor pairs = held.reshape({-1}).nonzero().view({-1});
  const torch::Tensor si =
      idx.repeat_interleave(classes).index_select(0, pairs);
  const torch::Tensor ci =
      torch::arange(classes).repeat({b}).index_select(0, pairs);
  const torch::Tensor style =
      partner.defined()
          ? u.styles.index(
                {partner.repeat_interleave(classes).index_select(0, pairs), ci})
          : u.codes.index_select(0, ci);
  const torch::Tensor content = u.content.index_select(0, si);
  // The shape's change from the subject's neutral, mm: the residual
  // translation's change, or the decoded face less the neutral.
  const torch::Tensor change =
      u.residual
          ? u.g->decode_change(content, style, u.own.index_select(0, si)) *
                u.std
          : DenormalizeFaces(u.g->decode(content, style), u.mean, u.std) -
                u.t.neutral.index_select(0, si);
  const torch::Tensor target = u.t.change.index_select(0, idx)
                                   .reshape({b * classes, -1, 3})
                                   .index_select(0, pairs);
  return SupportLoss(change, target, support_mm);
}

// The subject `offset` (in [1, subjects - 1]) after each, cyclically: a
// partner other than itself.
torch::Tensor Partners(const torch::Tensor& idx, int64_t subjects,
                       int64_t offset = 1) {
  return (idx + offset).remainder(subjects);
}

// BatchLoss over every subject, two at a time, without gradients: the rig,
// or with `transfer` each subject's transfer from the next one's samples.
double FullLoss(Tuning& u, double support_mm, bool transfer) {
  torch::NoGradGuard ng;
  const int64_t n = u.t.neutral.size(0);
  double sum = 0;
  for (int64_t i = 0; i < n; i += 2) {
    const torch::Tensor idx = torch::arange(i, std::min(i + 2, n));
    const torch::Tensor partner = transfer ? Partners(idx, n) : torch::Tensor();
    sum += BatchLoss(u, idx, partner, support_mm).item<double>() * idx.size(0);
  }
  return sum / double(n);
}

// The style code of every training sample, [S, K, style] (zeros where the
// dataset holds none), a few subjects at a time.
torch::Tensor SampleStyles(Tuning& u) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> out;
  const int64_t n = u.t.neutral.size(0);
  for (int64_t i = 0; i < n; ++i) {
    const torch::Tensor x = u.t.neutral[i].unsqueeze(0) + u.t.change[i];
    out.push_back(u.g->style(NormalizeFaces(x, u.mean, u.std)).unsqueeze(0));
  }
  return torch::cat(out, 0);
}

absl::StatusOr<Tuning> StartTuning(const BundleContents& bundle,
                                   const Dataset& ds,
                                   const std::vector<int>& train_subjects,
                                   bool sample_styles) {
  ASSIGN_OR_RETURN(auto topology, internal::LoadTopology(bundle));
  Tuning u;
  ASSIGN_OR_RETURN(u.g, internal::LoadGenerator(bundle, topology));
  ASSIGN_OR_RETURN(
      u.t, CollectTargets(ds, train_subjects, bundle.neutral_expression));
  return internal::Guarded(
      absl::StatusCode::kInternal, "rig tuning",
      [&]() -> absl::StatusOr<Tuning> {
        u.residual = bundle.architecture.residual;
        u.mean = FaceTensor(bundle.mean);
        u.std = FaceTensor(bundle.std);
        torch::NoGradGuard ng;
        const torch::Tensor x = NormalizeFaces(u.t.neutral, u.mean, u.std);
        u.content = u.g->content(x);
        u.own = u.g->style(x);
        if (sample_styles) u.styles = SampleStyles(u);
        std::vector<torch::Tensor> rows;
        for (const auto& c : bundle.class_styles) {
          rows.push_back(torch::tensor(c, torch::kFloat).unsqueeze(0));
        }
        u.codes = torch::cat(rows, 0);
        return u;
      });
}

// Adam over the codes and, with a decoder rate, the decoder's parameters.
torch::optim::Adam MakeOptimizer(Tuning& u, const RigTuningOptions& o,
                                 bool* decoder_tuned) {
  std::vector<torch::optim::OptimizerParamGroup> groups;
  u.codes.set_requires_grad(o.codes_lr > 0);
  if (o.codes_lr > 0) {
    groups.emplace_back(
        std::vector<torch::Tensor>{u.codes},
        std::make_unique<torch::optim::AdamOptions>(o.codes_lr));
  }
  std::vector<torch::Tensor> decoder;
  for (const auto& p : u.g->named_parameters()) {
    const bool tuned = o.decoder_lr > 0 && IsDecoderParameter(p.key());
    p.value().set_requires_grad(tuned);
    if (tuned) decoder.push_back(p.value());
  }
  *decoder_tuned = !decoder.empty();
  if (*decoder_tuned) {
    groups.emplace_back(
        decoder, std::make_unique<torch::optim::AdamOptions>(o.decoder_lr));
  }
  return torch::optim::Adam(std::move(groups));
}

// The subjects of each step: shuffled passes over all of them.
class SubjectSampler {
 public:
  SubjectSampler(int64_t n, uint64_t seed) : rng_(seed), order_(size_t(n)) {
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = int64_t(i);
    next_ = order_.size();
  }
  torch::Tensor Next(int64_t count) {
    std::vector<int64_t> pick;
    while (int64_t(pick.size()) < count) {
      if (next_ == order_.size()) {
        std::shuffle(order_.begin(), order_.end(), rng_);
        next_ = 0;
      }
      pick.push_back(order_[next_++]);
    }
    return torch::tensor(pick);
  }

 private:
  std::mt19937_64 rng_;
  std::vector<int64_t> order_;
  size_t next_ = 0;
};

}  // namespace

absl::StatusOr<RigTuningResult> TuneRig(const BundleContents& bundle,
                                        const Dataset& ds,
                                        const std::vector<int>& train_subjects,
                                        const RigTuningOptions& o,
                                        const RigTuningLog& log) {
  RETURN_IF_ERROR(CheckOptions(o));
  torch::set_num_threads(o.threads);
  const bool transfer = o.transfer_weight > 0;
  ASSIGN_OR_RETURN(Tuning u, StartTuning(bundle, ds, train_subjects, transfer));
  const int64_t n = u.t.neutral.size(0);
  if (transfer && n < 2) {
    return absl::FailedPreconditionError(
        "the transfer term needs two training subjects with neutrals");
  }
  return internal::Guarded(
      absl::StatusCode::kInternal, "rig tuning",
      [&]() -> absl::StatusOr<RigTuningResult> {
        RigTuningResult result;
        result.before_mm = FullLoss(u, o.support_mm, false);
        if (transfer)
          result.transfer_before_mm = FullLoss(u, o.support_mm, true);
        bool decoder_tuned = false;
        torch::optim::Adam adam = MakeOptimizer(u, o, &decoder_tuned);
        SubjectSampler sampler(n, o.seed);
        std::mt19937_64 offsets(o.seed + 1);
        for (int64_t step = 0; step < o.steps; ++step) {
          const torch::Tensor idx = sampler.Next(o.subjects_per_step);
          torch::Tensor loss = BatchLoss(u, idx, {}, o.support_mm);
          if (transfer) {
            const int64_t offset = 1 + int64_t(offsets() % uint64_t(n - 1));
            loss = loss + o.transfer_weight *
                              BatchLoss(u, idx, Partners(idx, n, offset),
                                        o.support_mm);
          }
          adam.zero_grad();
          loss.backward();
          adam.step();
          if (log && (step % 10 == 0 || step + 1 == o.steps)) {
            log(step, loss.item<double>());
          }
        }
        result.after_mm = FullLoss(u, o.support_mm, false);
        if (transfer)
          result.transfer_after_mm = FullLoss(u, o.support_mm, true);
        const torch::Tensor tuned = u.codes.detach().contiguous();
        for (int64_t c = 0; c < tuned.size(0); ++c) {
          const float* p = tuned[c].data_ptr<float>();
          result.class_styles.emplace_back(p, p + tuned.size(1));
        }
        if (decoder_tuned) {
          std::ostringstream weights;
          torch::save(u.g, weights);
          result.generator_weights = weights.str();
        }
        return result;
      });
}

}  // namespace facetune::trainer
