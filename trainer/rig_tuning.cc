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
      o.support_mm < 0 || o.transfer_weight < 0 || o.neutralize_weight < 0 ||
      o.still_weight < 0 || o.threads < 1) {
    return absl::InvalidArgumentError(
        "rig tuning needs steps >= 1, subjects per step >= 1, a positive "
        "codes or decoder learning rate, support >= 0, term weights >= 0 and "
        "threads >= 1");
  }
  return absl::OkStatus();
}

// Mean over the batch of each shape's mean vertex distance (mm) on its
// support (every vertex for a shape that moves none, the neutral), plus
// `still_weight` times the mean distance over the rest of the face.
torch::Tensor SupportLoss(const torch::Tensor& predicted,
                          const torch::Tensor& target, double support_mm,
                          double still_weight) {
  const torch::Tensor moved = target.norm(2, -1);  // [B, V]
  torch::Tensor mask = (moved > support_mm).to(torch::kFloat);
  const torch::Tensor count = mask.sum(-1, /*keepdim=*/true);
  mask = torch::where(count > 0, mask, torch::ones_like(mask));
  const torch::Tensor distance =
      ((predicted - target).pow(2).sum(-1) + 1e-12).sqrt();
  torch::Tensor loss = (distance * mask).sum(-1) / mask.sum(-1);
  if (still_weight > 0) {
    const torch::Tensor still = 1 - mask;
    loss = loss + still_weight * (distance * still).sum(-1) /
                      still.sum(-1).clamp_min(1);
  }
  return loss.mean();
}

// The frozen inputs of tuning and what it tunes.
struct Tuning {
  Generator g{nullptr};
  bool residual = true;   // GeneratorOptions::residual
  int64_t neutral = 0;    // the neutral class
  torch::Tensor mean;     // [1, V, 3] mm
  torch::Tensor std;      // [1, V, 3] mm
  torch::Tensor content;  // [S, content] of the neutrals
  torch::Tensor own;      // [S, style] of the neutrals
  // Of every sample (zeros where the dataset holds none), for the transfer
  // and neutralize terms: [S, K, style] and [S, K, content].
  torch::Tensor styles, contents;
  torch::Tensor codes;  // [K, style], tuned
  RigTargets t;
};

// What a loss term scores: the rig (each subject's neutral in each class by
// the class codes), Transfer from a mesh (in each class by a partner's
// sample's style) or Neutralize (each sample to the neutral class's code).
enum class Term { kRig, kTransfer, kNeutralize };

// The loss of `term` on subjects `idx` [B] int64, every class each holds
// (and, for the transfer term, its partner holds too); partner [B] for the
// transfer term only.
torch::Tensor BatchLoss(Tuning& u, const torch::Tensor& idx, Term term,
                        const torch::Tensor& partner,
                        const RigTuningOptions& o) {
  const int64_t classes = u.t.change.size(1);
  const int64_t b = idx.size(0);
  torch::Tensor held = u.t.has.index_select(0, idx);
  if (term == Term::kTransfer) held = held & u.t.has.index_select(0, partner);
  const torch::Tensor pairs = held.reshape({-1}).nonzero().view({-1});
  const torch::Tensor si =
      idx.repeat_interleave(classes).index_select(0, pairs);
  const torch::Tensor ci =
      torch::arange(classes).repeat({b}).index_select(0, pairs);
  const torch::Tensor sample_change = u.t.change.index_select(0, idx)
                                          .reshape({b * classes, -1, 3})
                                          .index_select(0, pairs);
  torch::Tensor content = u.content.index_select(0, si);
  torch::Tensor from = u.own.index_select(0, si);
  torch::Tensor base = u.t.neutral.index_select(0, si);
  torch::Tensor style, target = sample_change;
  if (term == Term::kRig) {
    style = u.codes.index_select(0, ci);
  } else if (term == Term::kTransfer) {
    style = u.styles.index(
        {partner.repeat_interleave(classes).index_select(0, pairs), ci});
  } else {
    content = u.contents.index({si, ci});
    from = u.styles.index({si, ci});
    style = u.codes.narrow(0, u.neutral, 1).expand({ci.size(0), -1});
    base = base + sample_change;
    target = -sample_change;
  }
  // The face's change, mm: the residual translation's change, or the
  // decoded face less the face.
  const torch::Tensor change =
      u.residual
          ? u.g->decode_change(content, style, from) * u.std
          : DenormalizeFaces(u.g->decode(content, style), u.mean, u.std) - base;
  return SupportLoss(change, target, o.support_mm, o.still_weight);
}

// The subject `offset` (in [1, subjects - 1]) after each, cyclically: a
// partner other than itself.
torch::Tensor Partners(const torch::Tensor& idx, int64_t subjects,
                       int64_t offset = 1) {
  return (idx + offset).remainder(subjects);
}

// BatchLoss of `term` over every subject, two at a time, without
// gradients (the transfer term: each subject from the next one's samples).
double FullLoss(Tuning& u, Term term, const RigTuningOptions& o) {
  torch::NoGradGuard ng;
  const int64_t n = u.t.neutral.size(0);
  double sum = 0;
  for (int64_t i = 0; i < n; i += 2) {
    const torch::Tensor idx = torch::arange(i, std::min(i + 2, n));
    const torch::Tensor partner =
        term == Term::kTransfer ? Partners(idx, n) : torch::Tensor();
    sum += BatchLoss(u, idx, term, partner, o).item<double>() * idx.size(0);
  }
  return sum / double(n);
}

// The style and content codes of every training sample (above).
void EncodeSamples(Tuning& u) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> styles, contents;
  const int64_t n = u.t.neutral.size(0);
  for (int64_t i = 0; i < n; ++i) {
    const torch::Tensor x = NormalizeFaces(
        u.t.neutral[i].unsqueeze(0) + u.t.change[i], u.mean, u.std);
    styles.push_back(u.g->style(x).unsqueeze(0));
    contents.push_back(u.g->content(x).unsqueeze(0));
  }
  u.styles = torch::cat(styles, 0);
  u.contents = torch::cat(contents, 0);
}

absl::StatusOr<Tuning> StartTuning(const BundleContents& bundle,
                                   const Dataset& ds,
                                   const std::vector<int>& train_subjects,
                                   bool encode_samples) {
  ASSIGN_OR_RETURN(auto topology, internal::LoadTopology(bundle));
  Tuning u;
  ASSIGN_OR_RETURN(u.g, internal::LoadGenerator(bundle, topology));
  ASSIGN_OR_RETURN(
      u.t, CollectTargets(ds, train_subjects, bundle.neutral_expression));
  return internal::Guarded(
      absl::StatusCode::kInternal, "rig tuning",
      [&]() -> absl::StatusOr<Tuning> {
        u.residual = bundle.architecture.residual;
        u.neutral = bundle.neutral_expression;
        u.mean = FaceTensor(bundle.mean);
        u.std = FaceTensor(bundle.std);
        torch::NoGradGuard ng;
        const torch::Tensor x = NormalizeFaces(u.t.neutral, u.mean, u.std);
        u.content = u.g->content(x);
        u.own = u.g->style(x);
        if (encode_samples) EncodeSamples(u);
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
  const bool neutralize = o.neutralize_weight > 0;
  ASSIGN_OR_RETURN(Tuning u, StartTuning(bundle, ds, train_subjects,
                                         transfer || neutralize));
  const int64_t n = u.t.neutral.size(0);
  if (transfer && n < 2) {
    return absl::FailedPreconditionError(
        "the transfer term needs two training subjects with neutrals");
  }
  return internal::Guarded(
      absl::StatusCode::kInternal, "rig tuning",
      [&]() -> absl::StatusOr<RigTuningResult> {
        RigTuningResult result;
        const auto measure = [&](double* rig, double* tr, double* neu) {
          *rig = FullLoss(u, Term::kRig, o);
          if (transfer) *tr = FullLoss(u, Term::kTransfer, o);
          if (neutralize) *neu = FullLoss(u, Term::kNeutralize, o);
        };
        measure(&result.before_mm, &result.transfer_before_mm,
                &result.neutralize_before_mm);
        bool decoder_tuned = false;
        torch::optim::Adam adam = MakeOptimizer(u, o, &decoder_tuned);
        SubjectSampler sampler(n, o.seed);
        std::mt19937_64 offsets(o.seed + 1);
        for (int64_t step = 0; step < o.steps; ++step) {
          const torch::Tensor idx = sampler.Next(o.subjects_per_step);
          torch::Tensor loss = BatchLoss(u, idx, Term::kRig, {}, o);
          if (transfer) {
            const int64_t offset = 1 + int64_t(offsets() % uint64_t(n - 1));
            loss = loss +
                   o.transfer_weight * BatchLoss(u, idx, Term::kTransfer,
                                                 Partners(idx, n, offset), o);
          }
          if (neutralize) {
            loss = loss + o.neutralize_weight *
                              BatchLoss(u, idx, Term::kNeutralize, {}, o);
          }
          adam.zero_grad();
          loss.backward();
          adam.step();
          if (log && (step % 10 == 0 || step + 1 == o.steps)) {
            log(step, loss.item<double>());
          }
        }
        measure(&result.after_mm, &result.transfer_after_mm,
                &result.neutralize_after_mm);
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
