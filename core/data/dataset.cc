#include "core/data/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <numeric>
#include <random>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/mesh_io.h"
#include "core/mesh/validate.h"
#include "core/util/parallel.h"
#include "core/util/status_macros.h"

namespace facetune {
namespace fs = std::filesystem;
namespace {

void DefaultWarn(const std::string& message) {
  std::cerr << "warning: " << message << "\n";
}

// One file to read and where its sample goes.
struct Job {
  std::string path;
  int subject;
  int expression;
  int frame;
};

// Reads every job's mesh (in parallel) and checks each against one topology.
absl::StatusOr<std::vector<FaceSample>> ReadJobs(const std::vector<Job>& jobs,
                                                 const Mesh* topology,
                                                 int threads,
                                                 Mesh* out_topology) {
  std::vector<absl::StatusOr<Mesh>> meshes(jobs.size());
  ParallelFor(static_cast<int64_t>(jobs.size()), threads,
              [&](int64_t i) { meshes[i] = ReadMesh(jobs[i].path); });
  std::vector<FaceSample> samples;
  samples.reserve(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (!meshes[i].ok()) return meshes[i].status();
    if (topology == nullptr) {
      *out_topology = *meshes[i];
      topology = out_topology;
    } else if (absl::Status same = CheckSameTopology(*meshes[i], *topology);
               !same.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat(jobs[i].path, ": ", same.message()));
    }
    FaceSample s;
    s.subject = jobs[i].subject;
    s.expression = jobs[i].expression;
    s.frame = jobs[i].frame;
    s.positions = std::move(meshes[i]->positions);
    samples.push_back(std::move(s));
  }
  if (topology != out_topology) *out_topology = *topology;
  return samples;
}

std::vector<std::string> SortedSubdirectories(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory()) names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// One CoMA sequence's frames, (frame number, path), sorted by frame number.
using ComaFrames = std::vector<std::pair<int, std::string>>;
// subject -> sequence -> frames.
using ComaTree = std::map<std::string, std::map<std::string, ComaFrames>>;

// The frames <seq>.NNNNNN.ply in `dir`, sorted by frame number; other files
// are ignored, and names whose NNNNNN is not a number are skipped with a
// warning.
ComaFrames ListComaFrames(const fs::path& dir, const std::string& seq,
                          const WarningCallback& warn) {
  ComaFrames frames;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    // <seq>.NNNNNN.ply
    const std::string prefix = seq + ".";
    if (name.size() <= prefix.size() + 4 || name.rfind(prefix, 0) != 0 ||
        e.path().extension() != ".ply") {
      continue;
    }
    int frame = 0;
    if (!absl::SimpleAtoi(
            name.substr(prefix.size(), name.size() - prefix.size() - 4),
            &frame)) {
      warn(absl::StrCat("unexpected file name ", e.path().string(),
                        ": skipped"));
      continue;
    }
    frames.emplace_back(frame, e.path().string());
  }
  std::sort(frames.begin(), frames.end());
  return frames;
}

// Every sequence of at least 2 frames under `root`
// (<root>/<subject>/<seq>/<seq>.NNNNNN.ply); shorter ones are skipped with a
// warning, subjects left without a sequence are dropped. Each kept sequence
// name is added to `classes` (with id 0).
ComaTree ScanComa(const std::string& root, const WarningCallback& warn,
                  std::map<std::string, int>* classes) {
  ComaTree tree;
  for (const std::string& subject : SortedSubdirectories(root)) {
    for (const std::string& seq :
         SortedSubdirectories(fs::path(root) / subject)) {
      auto& frames = tree[subject][seq];
      frames = ListComaFrames(fs::path(root) / subject / seq, seq, warn);
      if (frames.size() < 2) {
        warn(absl::StrCat("sequence ", subject, "/", seq,
                          " has fewer than 2 frames: skipped"));
        tree[subject].erase(seq);
        continue;
      }
      (*classes)[seq] = 0;
    }
    if (tree[subject].empty()) tree.erase(subject);
  }
  return tree;
}

// The index in [1, size) of the frame farthest from the first (mean vertex
// distance): the sequence's apex.
size_t ApexFrame(const std::vector<FaceSample>& all) {
  const Positions& first = all.front().positions;
  size_t apex = 1;
  double best = -1;
  for (size_t i = 1; i < all.size(); ++i) {
    const double avd = (all[i].positions - first).rowwise().norm().mean();
    if (avd > best) {
      best = avd;
      apex = i;
    }
  }
  return apex;
}

// Appends a sequence's first frame as the neutral (expression 0) and the
// frames within `frames_each_side` of its apex (never the first) as
// `expression`.
void AppendApexSamples(std::vector<FaceSample> all, int expression,
                       int frames_each_side, std::vector<FaceSample>* out) {
  const size_t apex = ApexFrame(all);
  all.front().expression = 0;
  out->push_back(std::move(all.front()));
  const size_t lo =
      std::max<size_t>(1, apex - std::min<size_t>(apex, frames_each_side));
  const size_t hi = std::min(all.size() - 1, apex + frames_each_side);
  for (size_t i = lo; i <= hi; ++i) {
    all[i].expression = expression;
    out->push_back(std::move(all[i]));
  }
}

}  // namespace

int Dataset::Find(int subject, int expression) const {
  for (size_t i = 0; i < samples.size(); ++i) {
    if (samples[i].subject == subject && samples[i].expression == expression) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

std::vector<int> Dataset::SamplesOf(const std::vector<int>& subject_ids) const {
  std::vector<uint8_t> wanted(subjects.size(), 0);
  for (int s : subject_ids) {
    if (s >= 0 && s < static_cast<int>(wanted.size())) wanted[s] = 1;
  }
  std::vector<int> out;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (wanted[samples[i].subject]) out.push_back(static_cast<int>(i));
  }
  return out;
}

absl::StatusOr<std::vector<std::string>> ListFaceScapeClasses(
    const std::string& root) {
  if (!fs::is_directory(root)) {
    return absl::NotFoundError(
        absl::StrCat("no such dataset directory: ", root));
  }
  std::map<int, std::string> classes;  // 1-based file number -> name
  bool any_subject = false;
  for (const std::string& subject : SortedSubdirectories(root)) {
    const fs::path reg = fs::path(root) / subject / "models_reg";
    if (!fs::is_directory(reg)) continue;
    any_subject = true;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(reg, ec)) {
      if (e.path().extension() != ".obj") continue;
      const std::string stem = e.path().stem().string();
      const size_t cut = stem.find('_');
      int k = 0;
      if (cut == std::string::npos || cut + 1 == stem.size() ||
          !absl::SimpleAtoi(stem.substr(0, cut), &k) || k < 1) {
        continue;  // not <k>_<name>.obj
      }
      const std::string name = stem.substr(cut + 1);
      auto [it, added] = classes.emplace(k, name);
      if (!added && it->second != name) {
        return absl::InvalidArgumentError(
            absl::StrCat(e.path().string(), ": class ", k, " is \"", it->second,
                         "\" in other subjects"));
      }
    }
  }
  if (!any_subject || classes.empty()) {
    return absl::NotFoundError(absl::StrCat(
        "no FaceScape subjects under ", root,
        " (expected <root>/<subject>/models_reg/<k>_<expression>.obj)"));
  }
  std::vector<std::string> names;
  for (const auto& [k, name] : classes) {
    if (k != static_cast<int>(names.size()) + 1) {
      return absl::InvalidArgumentError(
          absl::StrCat(root, ": no subject has class ", names.size() + 1,
                       " (files <k>_<name>.obj number the classes 1, 2, ...)"));
    }
    names.push_back(name);
  }
  if (names.front() != "neutral") {
    return absl::InvalidArgumentError(absl::StrCat(
        root, ": class 1 is \"", names.front(), "\", not \"neutral\""));
  }
  return names;
}

absl::StatusOr<Dataset> LoadFaceScape(const std::string& root,
                                      const FaceScapeOptions& options) {
  const WarningCallback warn = options.warn ? options.warn : DefaultWarn;
  Dataset ds;
  ASSIGN_OR_RETURN(ds.expressions, ListFaceScapeClasses(root));
  std::vector<Job> jobs;
  for (const std::string& subject : SortedSubdirectories(root)) {
    const fs::path reg = fs::path(root) / subject / "models_reg";
    if (!fs::is_directory(reg)) continue;
    std::vector<Job> mine;
    const int id = static_cast<int>(ds.subjects.size());
    for (size_t k = 0; k < ds.expressions.size(); ++k) {
      const fs::path file =
          reg / absl::StrCat(k + 1, "_", ds.expressions[k], ".obj");
      if (!fs::exists(file)) {
        warn(absl::StrCat("missing ", file.string(), ": skipped"));
        continue;
      }
      mine.push_back({file.string(), id, static_cast<int>(k), -1});
    }
    if (mine.empty() || mine.front().expression != 0) {
      warn(absl::StrCat("subject ", subject, " has no neutral: skipped"));
      continue;
    }
    ds.subjects.push_back(subject);
    jobs.insert(jobs.end(), mine.begin(), mine.end());
  }
  if (ds.subjects.empty()) {
    return absl::NotFoundError(
        absl::StrCat("no FaceScape subjects with a neutral under ", root));
  }
  ASSIGN_OR_RETURN(ds.samples, ReadJobs(jobs, options.topology, options.threads,
                                        &ds.topology));
  return ds;
}

absl::StatusOr<Dataset> LoadComa(const std::string& root,
                                 const ComaOptions& options) {
  const WarningCallback warn = options.warn ? options.warn : DefaultWarn;
  if (!fs::is_directory(root)) {
    return absl::NotFoundError(
        absl::StrCat("no such dataset directory: ", root));
  }
  std::map<std::string, int> classes;
  const ComaTree tree = ScanComa(root, warn, &classes);
  if (tree.empty()) {
    return absl::NotFoundError(absl::StrCat(
        "no CoMA sequences under ", root,
        " (expected <root>/<subject>/<expression>/<expression>.NNNNNN.ply)"));
  }
  Dataset ds;
  ds.expressions.push_back("neutral");
  for (auto& [name, id] : classes) {
    id = static_cast<int>(ds.expressions.size());
    ds.expressions.push_back(name);
  }
  Mesh topology;
  const Mesh* topo = options.topology;
  for (const auto& [subject, seqs] : tree) {
    const int sid = static_cast<int>(ds.subjects.size());
    ds.subjects.push_back(subject);
    for (const auto& [seq, frames] : seqs) {
      // Read the whole sequence to find its apex.
      std::vector<Job> jobs;
      for (const auto& [frame, path] : frames)
        jobs.push_back({path, sid, 0, frame});
      ASSIGN_OR_RETURN(std::vector<FaceSample> all,
                       ReadJobs(jobs, topo, options.threads, &topology));
      if (topo == nullptr) {
        ds.topology = topology;
        topo = &ds.topology;
      }
      AppendApexSamples(std::move(all), classes.at(seq),
                        options.frames_each_side, &ds.samples);
    }
  }
  if (ds.topology.num_vertices() == 0 && topo != nullptr) ds.topology = *topo;
  std::stable_sort(ds.samples.begin(), ds.samples.end(),
                   [](const FaceSample& a, const FaceSample& b) {
                     return std::tie(a.subject, a.expression, a.frame) <
                            std::tie(b.subject, b.expression, b.frame);
                   });
  return ds;
}

Split SplitBySubject(const Dataset& dataset, double test_fraction,
                     uint64_t seed) {
  return SplitBySubject(dataset, test_fraction, 0.0, seed);
}

Split SplitBySubject(const Dataset& dataset, double test_fraction,
                     double val_fraction, uint64_t seed) {
  const int n = static_cast<int>(dataset.subjects.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  int n_test = static_cast<int>(std::lround(test_fraction * n));
  if (n >= 2) n_test = std::clamp(n_test, 1, n - 1);
  n_test = std::clamp(n_test, 0, n);
  int n_val = 0;
  if (val_fraction > 0) {
    n_val = std::max(static_cast<int>(std::lround(val_fraction * n)), 2);
    n_val = std::clamp(n_val, 0, std::max(n - n_test - 1, 0));
  }
  const auto test_end = order.begin() + n_test;
  const auto val_end = test_end + n_val;
  Split split;
  split.test_subjects.assign(order.begin(), test_end);
  split.val_subjects.assign(test_end, val_end);
  split.train_subjects.assign(val_end, order.end());
  for (std::vector<int>* part :
       {&split.train_subjects, &split.val_subjects, &split.test_subjects}) {
    std::sort(part->begin(), part->end());
  }
  return split;
}

namespace {

// FNV-1a over 8-byte words (the tail zero-padded), for DatasetFingerprint.
class WordHash {
 public:
  void Bytes(const void* data, size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    size_t i = 0;
    for (; i + 8 <= size; i += 8) {
      uint64_t w;
      std::memcpy(&w, p + i, 8);
      Word(w);
    }
    if (i < size) {
      uint64_t w = 0;
      std::memcpy(&w, p + i, size - i);
      Word(w);
    }
  }
  void Word(uint64_t w) { h_ = (h_ ^ w) * 0x100000001b3ull; }
  void String(const std::string& s) {
    Word(s.size());
    Bytes(s.data(), s.size());
  }
  uint64_t Final() const {  // splitmix64's finalizer
    uint64_t z = h_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }

 private:
  uint64_t h_ = 0xcbf29ce484222325ull;
};

}  // namespace

std::string DatasetFingerprint(const Dataset& dataset) {
  WordHash h;
  h.String("facetune dataset v1");
  h.Word(dataset.subjects.size());
  for (const std::string& s : dataset.subjects) h.String(s);
  h.Word(dataset.expressions.size());
  for (const std::string& e : dataset.expressions) h.String(e);
  const Triangles& t = dataset.topology.triangles;
  h.Word(static_cast<uint64_t>(t.size()));
  h.Bytes(t.data(), sizeof(int32_t) * t.size());
  h.Word(dataset.samples.size());
  for (const FaceSample& x : dataset.samples) {
    h.Word(static_cast<uint32_t>(x.subject));
    h.Word(static_cast<uint32_t>(x.expression));
    h.Word(static_cast<uint64_t>(static_cast<int64_t>(x.frame)));
    h.Word(static_cast<uint64_t>(x.positions.rows()));
    h.Bytes(x.positions.data(), sizeof(float) * x.positions.size());
  }
  return absl::StrCat(absl::Hex(h.Final(), absl::kZeroPad16));
}

absl::StatusOr<VertexStats> ComputeVertexStats(const Dataset& dataset,
                                               const std::vector<int>& subjects,
                                               float min_std) {
  const std::vector<int> idx = dataset.SamplesOf(subjects);
  if (idx.empty()) {
    return absl::InvalidArgumentError("no samples for the statistics");
  }
  const int64_t v = dataset.topology.num_vertices();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(v, 3);
  Eigen::MatrixXd sum_sq = Eigen::MatrixXd::Zero(v, 3);
  for (int i : idx) {
    const Eigen::MatrixXd p = dataset.samples[i].positions.cast<double>();
    sum += p;
    sum_sq += p.cwiseProduct(p);
  }
  const double n = static_cast<double>(idx.size());
  const Eigen::MatrixXd mean = sum / n;
  const Eigen::MatrixXd var =
      (sum_sq / n - mean.cwiseProduct(mean)).cwiseMax(0.0);
  VertexStats stats;
  stats.mean = mean.cast<float>();
  stats.std = var.cwiseSqrt().cast<float>().cwiseMax(min_std);
  return stats;
}

std::vector<uint8_t> ClassSupportWeights(const Dataset& ds,
                                         const std::vector<int>& subjects,
                                         float support_mm) {
  const size_t classes = ds.expressions.size();
  const int64_t v = ds.topology.num_vertices();
  std::vector<Eigen::ArrayXf> motion(classes, Eigen::ArrayXf::Zero(v));
  std::vector<int> count(classes, 0);
  for (int s : subjects) {
    const int neutral = ds.Find(s, 0);
    if (neutral < 0) continue;
    for (size_t k = 1; k < classes; ++k) {
      const int i = ds.Find(s, static_cast<int>(k));
      if (i < 0) continue;
      motion[k] += (ds.samples[i].positions - ds.samples[neutral].positions)
                       .rowwise()
                       .norm()
                       .array();
      count[k] += 1;
    }
  }
  if (std::all_of(count.begin(), count.end(), [](int n) { return n == 0; })) {
    return {};
  }
  std::vector<uint8_t> out(classes * static_cast<size_t>(v), 255);
  for (size_t k = 1; k < classes; ++k) {
    if (count[k] == 0) continue;
    const Eigen::ArrayXf w =
        (motion[k] / static_cast<float>(count[k]) / support_mm).min(1.0f);
    for (int64_t j = 0; j < v; ++j) {
      out[k * v + j] = static_cast<uint8_t>(std::lround(255.0f * w[j]));
    }
  }
  return out;
}

}  // namespace facetune
