#include "core/eval/metrics.h"

#include <algorithm>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace {

void Add(ErrorSummary* s, int expression, double err) {
  s->per_expression[expression] += err;
  s->count[expression] += 1;
  s->overall += err;
}

void Finish(ErrorSummary* s) {
  int total = 0;
  for (auto& [e, sum] : s->per_expression) {
    total += s->count[e];
    sum /= s->count[e];
  }
  if (total > 0) s->overall /= total;
}

absl::Status CheckShape(const Positions& got, const Positions& want,
                        const char* what) {
  if (got.rows() != want.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, " returned ", got.rows(), " vertices, expected ", want.rows()));
  }
  return absl::OkStatus();
}

}  // namespace

double Avd(const Positions& a, const Positions& b) {
  if (a.rows() == 0) return 0.0;
  return (a - b).rowwise().norm().cast<double>().mean();
}

std::vector<float> VertexDistances(const Positions& a, const Positions& b) {
  const Eigen::VectorXf d = (a - b).rowwise().norm();
  return std::vector<float>(d.data(), d.data() + d.size());
}

std::vector<Triplet> SampleTriplets(const Dataset& dataset,
                                    const std::vector<int>& subjects,
                                    const TripletOptions& options) {
  std::mt19937_64 rng(options.seed);
  std::vector<Triplet> out;
  for (int e = 1; e < static_cast<int>(dataset.expressions.size()); ++e) {
    std::vector<int> have;
    for (int c : subjects) {
      if (dataset.Find(c, 0) >= 0 && dataset.Find(c, e) >= 0) have.push_back(c);
    }
    if (have.size() < 2) continue;
    std::uniform_int_distribution<size_t> pick(0, have.size() - 1);
    for (int i = 0; i < options.per_expression; ++i) {
      const size_t a = pick(rng);
      size_t b = pick(rng);
      while (b == a) b = pick(rng);
      out.push_back({have[a], have[b], e});
    }
  }
  return out;
}

absl::StatusOr<ErrorSummary> EvaluateTransfer(
    const Dataset& dataset, const std::vector<Triplet>& triplets,
    const TransferFn& transfer, ErrorSummary* still_part) {
  ErrorSummary s, still;
  for (const Triplet& t : triplets) {
    const int cn = dataset.Find(t.content_subject, 0);
    const int cs = dataset.Find(t.content_subject, t.expression);
    const int sn = dataset.Find(t.style_subject, 0);
    const int ss = dataset.Find(t.style_subject, t.expression);
    if (cn < 0 || cs < 0 || sn < 0 || ss < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("triplet (", t.content_subject, ", ", t.style_subject,
                       ", ", t.expression, ") refers to missing samples"));
    }
    TransferInputs in{
        &dataset.samples[cn].positions, &dataset.samples[ss].positions,
        &dataset.samples[sn].positions, t.content_subject, t.expression};
    ASSIGN_OR_RETURN(const Positions out, transfer(in));
    RETURN_IF_ERROR(CheckShape(out, dataset.samples[cs].positions, "transfer"));
    const Positions& truth = dataset.samples[cs].positions;
    Add(&s, t.expression, Avd(out, truth));
    if (still_part != nullptr) {
      const Positions& neutral = dataset.samples[cn].positions;
      double sum = 0;
      for (int64_t v = 0; v < truth.rows(); ++v) {
        if ((truth.row(v) - neutral.row(v)).norm() < kStillMm) {
          sum += (out.row(v) - truth.row(v)).norm();
        }
      }
      Add(&still, t.expression, sum / std::max<int64_t>(truth.rows(), 1));
    }
  }
  Finish(&s);
  if (still_part != nullptr) {
    Finish(&still);
    *still_part = std::move(still);
  }
  return s;
}

absl::StatusOr<ErrorSummary> EvaluateReconstruction(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& reconstruct) {
  ErrorSummary s;
  for (int i : dataset.SamplesOf(subjects)) {
    const FaceSample& x = dataset.samples[i];
    ASSIGN_OR_RETURN(const Positions out, reconstruct(x));
    RETURN_IF_ERROR(CheckShape(out, x.positions, "reconstruction"));
    Add(&s, x.expression, Avd(out, x.positions));
  }
  Finish(&s);
  return s;
}

absl::StatusOr<ErrorSummary> EvaluateNeutralization(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& neutralize) {
  ErrorSummary s;
  for (int i : dataset.SamplesOf(subjects)) {
    const FaceSample& x = dataset.samples[i];
    if (x.expression == 0) continue;
    const int n = dataset.Find(x.subject, 0);
    if (n < 0) continue;
    ASSIGN_OR_RETURN(const Positions out, neutralize(x));
    RETURN_IF_ERROR(CheckShape(out, x.positions, "neutralization"));
    Add(&s, x.expression, Avd(out, dataset.samples[n].positions));
  }
  Finish(&s);
  return s;
}

absl::StatusOr<double> EvaluateIdentityDecomposition(
    const Dataset& dataset, const std::vector<int>& subjects,
    const MeshFn& decompose) {
  double total = 0;
  int counted = 0;
  for (int c : subjects) {
    const std::vector<int> idx = dataset.SamplesOf({c});
    if (idx.size() < 2) continue;
    std::vector<Positions> y;
    for (int i : idx) {
      ASSIGN_OR_RETURN(Positions out, decompose(dataset.samples[i]));
      RETURN_IF_ERROR(
          CheckShape(out, dataset.samples[i].positions, "decomposition"));
      y.push_back(std::move(out));
    }
    Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(y[0].rows(), 3);
    for (const Positions& p : y) mean += p.cast<double>();
    mean /= static_cast<double>(y.size());
    Eigen::VectorXd var = Eigen::VectorXd::Zero(y[0].rows());
    for (const Positions& p : y) {
      var += (p.cast<double>() - mean).rowwise().squaredNorm();
    }
    var /= static_cast<double>(y.size());
    total += var.cwiseSqrt().mean();
    ++counted;
  }
  if (counted == 0) {
    return absl::InvalidArgumentError(
        "no subject with two or more samples for E_id_decomp");
  }
  return total / counted;
}

TransferFn OffsetCopy() {
  return [](const TransferInputs& in) -> absl::StatusOr<Positions> {
    return Positions(*in.content_neutral + *in.style_face - *in.style_neutral);
  };
}

absl::StatusOr<std::vector<Positions>> ClassMeanOffsets(
    const Dataset& dataset, const std::vector<int>& train_subjects) {
  const int64_t v = dataset.topology.num_vertices();
  std::vector<Eigen::MatrixXd> sum(dataset.expressions.size(),
                                   Eigen::MatrixXd::Zero(v, 3));
  std::vector<int> count(dataset.expressions.size(), 0);
  for (int i : dataset.SamplesOf(train_subjects)) {
    const FaceSample& x = dataset.samples[i];
    const int n = dataset.Find(x.subject, 0);
    if (n < 0) continue;
    sum[x.expression] +=
        (x.positions - dataset.samples[n].positions).cast<double>();
    ++count[x.expression];
  }
  std::vector<Positions> offsets;
  for (size_t e = 0; e < sum.size(); ++e) {
    if (count[e] == 0 && e != 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "class ", dataset.expressions[e], " has no training sample"));
    }
    offsets.push_back(count[e] ? Positions((sum[e] / count[e]).cast<float>())
                               : Positions(Positions::Zero(v, 3)));
  }
  return offsets;
}

absl::StatusOr<MeshFn> ClassMeanOffsetNeutralizer(
    const Dataset& dataset, const std::vector<int>& train_subjects) {
  ASSIGN_OR_RETURN(std::vector<Positions> mean,
                   ClassMeanOffsets(dataset, train_subjects));
  auto offsets =
      std::make_shared<const std::vector<Positions>>(std::move(mean));
  return MeshFn([offsets](const FaceSample& x) -> absl::StatusOr<Positions> {
    return Positions(x.positions - (*offsets)[x.expression]);
  });
}

absl::StatusOr<TransferFn> ClassMeanOffsetTransfer(
    const Dataset& dataset, const std::vector<int>& train_subjects) {
  ASSIGN_OR_RETURN(std::vector<Positions> mean,
                   ClassMeanOffsets(dataset, train_subjects));
  auto offsets =
      std::make_shared<const std::vector<Positions>>(std::move(mean));
  return TransferFn(
      [offsets](const TransferInputs& in) -> absl::StatusOr<Positions> {
        if (in.expression < 0 ||
            in.expression >= static_cast<int>(offsets->size())) {
          return absl::InvalidArgumentError(
              "class-mean offset transfer needs the triplet's class");
        }
        return Positions(*in.content_neutral + (*offsets)[in.expression]);
      });
}

ErrorSummary Restrict(const ErrorSummary& summary,
                      const std::vector<int>& classes) {
  ErrorSummary out;
  double sum = 0;
  int n = 0;
  for (int c : classes) {
    const auto m = summary.per_expression.find(c);
    const auto k = summary.count.find(c);
    if (m == summary.per_expression.end() || k == summary.count.end() ||
        k->second == 0) {
      continue;
    }
    out.per_expression[c] = m->second;
    out.count[c] = k->second;
    sum += m->second * k->second;
    n += k->second;
  }
  out.overall = n > 0 ? sum / n : 0;
  return out;
}

}  // namespace facetune
