#include "trainer/compact_command.h"

#include <algorithm>
#include <iomanip>
#include <iostream>
#include <set>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/data/dataset.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/util/limits.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

// The faces the change is measured on: up to `max` samples of the bundle's
// test subjects in `data_dir` (every subject when it stores no split),
// evenly spaced; the template without data.
absl::StatusOr<std::vector<Positions>> ScoredFaces(
    const CompactCommandOptions& o, const BundleContents& bundle,
    const FaceModel& model) {
  if (o.data_dir.empty())
    return std::vector<Positions>{model.template_mesh().positions};
  FaceScapeOptions load;
  load.threads = o.threads;
  load.topology = &model.template_mesh();
  ASSIGN_OR_RETURN(const Dataset ds, LoadFaceScape(o.data_dir, load));
  std::set<std::string> test;
  if (bundle.split) {
    test.insert(bundle.split->test_subjects.begin(),
                bundle.split->test_subjects.end());
  }
  std::vector<const FaceSample*> pool;
  for (const FaceSample& s : ds.samples) {
    if (test.empty() || test.count(ds.subjects[s.subject])) pool.push_back(&s);
  }
  if (pool.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(o.data_dir, " holds none of the bundle's test subjects"));
  }
  std::vector<Positions> faces;
  const size_t n = std::min<size_t>(pool.size(), std::max(1, o.max_faces));
  for (size_t i = 0; i < n; ++i) {
    faces.push_back(pool[i * pool.size() / n]->positions);
  }
  return faces;
}

struct Change {
  double max_mm = 0, sum_mm = 0;
  int64_t vertices = 0;
};

absl::Status AddChange(const FaceModel& a, const FaceModel& b,
                       const TransferRequest& request, Change& c) {
  ASSIGN_OR_RETURN(const TransferResult x, a.Transfer(request));
  ASSIGN_OR_RETURN(const TransferResult y, b.Transfer(request));
  for (size_t i = 0; i < x.faces.size(); ++i) {
    for (int64_t v = 0; v < x.faces[i].rows(); ++v) {
      const double d = (x.faces[i].row(v) - y.faces[i].row(v)).norm();
      c.max_mm = std::max(c.max_mm, d);
      c.sum_mm += d;
      ++c.vertices;
    }
  }
  return absl::OkStatus();
}

// The largest and mean output change over `faces`, in batches.
absl::StatusOr<Change> MeasureChange(const FaceModel& a, const FaceModel& b,
                                     const std::vector<Positions>& faces) {
  Change c;
  for (size_t start = 0; start < faces.size(); start += kMaxBatchFaces) {
    const std::vector<Positions> batch(
        faces.begin() + start,
        faces.begin() + std::min(faces.size(), start + kMaxBatchFaces));
    for (const std::string& e : a.expressions()) {
      RETURN_IF_ERROR(AddChange(a, b, {batch, StyleFromClass{e}}, c));
    }
    for (const Positions& style : faces) {
      RETURN_IF_ERROR(AddChange(a, b, {batch, StyleFromMesh{style}}, c));
    }
  }
  return c;
}

// The change of `bundle` with `names` in float16, against `original`.
absl::StatusOr<Change> ChangeWith(const BundleContents& bundle,
                                  const std::vector<std::string>& names,
                                  const FaceModel& original,
                                  const std::vector<Positions>& faces) {
  ASSIGN_OR_RETURN(const BundleContents half,
                   WithFloat16Tensors(bundle, names));
  ASSIGN_OR_RETURN(const auto rounded, FaceModel::Create(half));
  return MeasureChange(original, *rounded, faces);
}

void Print(const std::string& what, const Change& c) {
  std::cout << std::fixed << std::setprecision(5) << what << ": max "
            << c.max_mm << " mm, mean "
            << c.sum_mm / std::max<int64_t>(1, c.vertices) << " mm\n";
}

// Every candidate when they all fit the limit; else, those each moving the
// outputs least, added one at a time while the whole set stays within it.
absl::StatusOr<std::vector<std::string>> Choose(
    const CompactCommandOptions& o, const BundleContents& bundle,
    const FaceModel& original, const std::vector<Positions>& faces,
    Change& chosen_change) {
  ASSIGN_OR_RETURN(const std::vector<std::string> candidates,
                   Float16Candidates(bundle, o.min_elements));
  ASSIGN_OR_RETURN(chosen_change,
                   ChangeWith(bundle, candidates, original, faces));
  Print(absl::StrCat("all ", candidates.size(),
                     " tensors of >= ", o.min_elements, " elements"),
        chosen_change);
  if (chosen_change.max_mm <= o.max_change_mm) return candidates;
  std::vector<std::pair<double, std::string>> alone;
  for (const std::string& n : candidates) {
    ASSIGN_OR_RETURN(const Change c, ChangeWith(bundle, {n}, original, faces));
    Print(absl::StrCat("  ", n, " alone"), c);
    alone.emplace_back(c.max_mm, n);
  }
  std::sort(alone.begin(), alone.end());
  std::vector<std::string> chosen;
  chosen_change = Change();
  for (const auto& [max_mm, n] : alone) {
    if (max_mm > o.max_change_mm) break;
    std::vector<std::string> trial = chosen;
    trial.push_back(n);
    ASSIGN_OR_RETURN(const Change c,
                     ChangeWith(bundle, trial, original, faces));
    Print(absl::StrCat("  with ", n), c);
    if (c.max_mm <= o.max_change_mm) {
      chosen = std::move(trial);
      chosen_change = c;
    }
  }
  if (chosen.empty()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "every float16 tensor alone moves an output vertex by more than "
        "--max-change-mm ",
        o.max_change_mm, "; nothing written"));
  }
  return chosen;
}

// `compact` with the large float32 tensors (the candidates not chosen for
// float16) rounded to o.float32_mantissa_bits.
absl::StatusOr<BundleContents> RoundTheRest(
    const CompactCommandOptions& o, const BundleContents& bundle,
    const BundleContents& compact, const std::vector<std::string>& chosen) {
  ASSIGN_OR_RETURN(const std::vector<std::string> candidates,
                   Float16Candidates(bundle, o.min_elements));
  std::vector<std::string> rest;
  for (const std::string& n : candidates) {
    if (std::find(chosen.begin(), chosen.end(), n) == chosen.end()) {
      rest.push_back(n);
    }
  }
  std::cout << "rounding " << rest.size() << " float32 tensors to "
            << o.float32_mantissa_bits << " mantissa bits\n";
  return WithRoundedFloat32Tensors(compact, rest, o.float32_mantissa_bits);
}

}  // namespace

absl::Status RunCompact(const CompactCommandOptions& o) {
  ASSIGN_OR_RETURN(const BundleContents bundle, ReadBundle(o.model_path));
  ASSIGN_OR_RETURN(const auto original, FaceModel::Create(bundle));
  ASSIGN_OR_RETURN(const std::vector<Positions> faces,
                   ScoredFaces(o, bundle, *original));
  std::cout << "measuring on " << faces.size() << " faces x "
            << original->expressions().size() + faces.size()
            << " styles (Transfer by class and from each face's mesh)\n";
  Change c;
  ASSIGN_OR_RETURN(const std::vector<std::string> chosen,
                   Choose(o, bundle, *original, faces, c));
  ASSIGN_OR_RETURN(BundleContents compact, WithFloat16Tensors(bundle, chosen));
  if (o.float32_mantissa_bits < 23) {
    ASSIGN_OR_RETURN(compact, RoundTheRest(o, bundle, compact, chosen));
    ASSIGN_OR_RETURN(const auto rounded, FaceModel::Create(compact));
    ASSIGN_OR_RETURN(c, MeasureChange(*original, *rounded, faces));
    if (c.max_mm > o.max_change_mm) {
      Print("with the rest rounded", c);
      return absl::FailedPreconditionError(absl::StrCat(
          "rounding the float32 tensors to ", o.float32_mantissa_bits,
          " mantissa bits moves an output vertex by more than "
          "--max-change-mm ",
          o.max_change_mm, "; nothing written"));
    }
  }
  compact.compressed = o.compress;
  if (o.name.has_value()) {
    if (o.name->empty()) {
      return absl::InvalidArgumentError("--name must not be empty");
    }
    compact.name = *o.name;
  }
  ASSIGN_OR_RETURN(const std::string before, SerializeBundle(bundle));
  ASSIGN_OR_RETURN(const std::string after, SerializeBundle(compact));
  std::cout << "float16 tensors: " << compact.float16_tensors.size()
            << (o.compress ? "; compressed" : "") << "; bundle "
            << before.size() << " -> " << after.size() << " bytes\n";
  Print(absl::StrCat("output change over ", faces.size(), " faces"), c);
  RETURN_IF_ERROR(WriteBundle(o.out_path, compact));
  std::cout << "wrote " << o.out_path << "\n";
  return absl::OkStatus();
}

}  // namespace facetune::trainer
