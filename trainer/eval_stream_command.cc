#include "trainer/eval_stream_command.h"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/arkit_names.h"
#include "core/eval/stream_metrics.h"
#include "core/model/bundle.h"
#include "core/model/face_model.h"
#include "core/model/retarget_session.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"
#include "trainer/performance_frames.h"

namespace facetune::trainer {
namespace {

using json = nlohmann::json;

std::string SmoothingKey(const OneEuroOptions& s) {
  return absl::StrFormat("model_smoothed_mc%g_b%g", s.min_cutoff_hz, s.beta);
}

// One avatar's mesh-frame sequences of one condition into `meters` (by
// method key).
absl::Status ScoreMeshFrames(const EvalStreamOptions& o,
                             std::shared_ptr<const FaceModel> model,
                             const SequenceSubject& avatar,
                             const std::vector<Positions>& frames,
                             const Positions& performer_neutral,
                             const std::vector<Positions>& truth,
                             std::map<std::string, SequenceMeter>* meters) {
  std::vector<std::pair<std::string, std::optional<OneEuroOptions>>> runs = {
      {"model", std::nullopt}};
  for (const OneEuroOptions& s : o.smoothing)
    runs.emplace_back(SmoothingKey(s), s);
  for (const auto& [key, smoothing] : runs) {
    RetargetOptions ro;
    ro.performer_neutral = performer_neutral;
    ro.smoothing = smoothing;
    ro.fps = o.performance.fps;
    ASSIGN_OR_RETURN(auto session,
                     RetargetSession::Create(model, avatar.neutral, ro));
    SequenceMeter meter;
    for (size_t f = 0; f < frames.size(); ++f) {
      ASSIGN_OR_RETURN(const Positions out, session->MeshFrame(f, frames[f]));
      meter.Add(out, truth[f]);
    }
    (*meters)[key].Merge(meter);
  }
  SequenceMeter offset;
  for (size_t f = 0; f < frames.size(); ++f) {
    offset.Add(avatar.neutral + (frames[f] - performer_neutral), truth[f]);
  }
  (*meters)["offset_copy"].Merge(offset);
  return absl::OkStatus();
}

// Weight frames: the model's rig driven by the performance's ARKit
// weights, and ICT's shapes offset-copied with the same weights.
absl::Status ScoreWeightFrames(const EvalStreamOptions& o,
                               std::shared_ptr<const FaceModel> model,
                               const IctSynth& synth,
                               const SequenceSubject& avatar,
                               const Performance& performance,
                               const std::vector<Positions>& truth,
                               std::map<std::string, SequenceMeter>* meters) {
  RetargetOptions ro;
  ro.weight_names = performance.names;
  ro.fps = o.performance.fps;
  ASSIGN_OR_RETURN(auto session,
                   RetargetSession::Create(model, avatar.neutral, ro));
  SequenceMeter rig, ict;
  const IctModel& m = synth.model();
  for (size_t f = 0; f < truth.size(); ++f) {
    ASSIGN_OR_RETURN(const Positions out,
                     session->WeightFrame(f, performance.weights[f]));
    rig.Add(out, truth[f]);
    const std::vector<float> w = IctWeightsOfArkit(
        performance.names, performance.weights[f], m.blendshape_names);
    Positions copy = avatar.neutral;
    for (size_t k = 0; k < w.size(); ++k) {
      if (w[k] != 0) copy += w[k] * m.blendshapes[k];
    }
    ict.Add(copy, truth[f]);
  }
  (*meters)["model_rig_weights"].Merge(rig);
  (*meters)["ict_offset_copy_weights"].Merge(ict);
  return absl::OkStatus();
}

json MetersJson(const std::map<std::string, SequenceMeter>& meters) {
  json out = json::object();
  const SequenceMeter* base = nullptr;
  for (const char* b : {"offset_copy", "ict_offset_copy_weights"}) {
    if (meters.count(b)) base = &meters.at(b);
  }
  for (const auto& [key, m] : meters) {
    json j{{"frames", m.frames()},
           {"error_mm", m.mean_error_mm()},
           {"jitter_mm", m.jitter_mm()}};
    if (base != nullptr) {
      j["error_vs_baseline"] = m.mean_error_mm() / base->mean_error_mm();
      j["jitter_vs_baseline"] = m.jitter_mm() / base->jitter_mm();
    }
    out[key] = std::move(j);
  }
  return out;
}

std::string MarkdownTable(const json& sequences) {
  std::string md =
      "| sequence | method | error (mm) | vs baseline | jitter (mm) | vs "
      "baseline |\n| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [sequence, methods] : sequences.items()) {
    for (const auto& [method, m] : methods.items()) {
      md += absl::StrFormat(
          "| %s | %s | %.4f | %.3fx | %.5f | %.3fx |\n", sequence, method,
          m["error_mm"].get<double>(), m.value("error_vs_baseline", 1.0),
          m["jitter_mm"].get<double>(), m.value("jitter_vs_baseline", 1.0));
    }
  }
  return md;
}

// report.json and report.md of one evaluation.
absl::Status WriteReport(const EvalStreamOptions& o, const SequenceSetup& setup,
                         const json& sequences) {
  json smoothing = json::array();
  for (const OneEuroOptions& s : o.smoothing) {
    smoothing.push_back({{"key", SmoothingKey(s)},
                         {"min_cutoff_hz", s.min_cutoff_hz},
                         {"beta", s.beta},
                         {"d_cutoff_hz", s.d_cutoff_hz}});
  }
  json report{{"model", o.model_path},
              {"data", o.data_dir},
              {"part", SplitPartName(o.part)},
              {"performer", setup.performer.id},
              {"avatars", json::array()},
              {"performance",
               {{"seconds", o.performance.seconds},
                {"fps", o.performance.fps},
                {"seed", o.performance.seed},
                {"events_per_second", o.performance.events_per_second}}},
              {"noise_mm", o.noise_mm},
              {"smoothing", smoothing},
              {"sequences", sequences},
              {"command", o.command_line}};
  for (const SequenceSubject& a : setup.avatars)
    report["avatars"].push_back(a.id);
  std::filesystem::create_directories(o.report_dir);
  const std::string md = MarkdownTable(sequences);
  std::cout << md;
  RETURN_IF_ERROR(WriteFileAtomically(o.report_dir + "/report.json",
                                      report.dump(1) + "\n"));
  return WriteFileAtomically(
      o.report_dir + "/report.md",
      absl::StrCat("# Streams: ", o.model_path, " (", SplitPartName(o.part),
                   " subjects)\n\n`", o.command_line,
                   "`\n\nError: mean vertex distance per frame; jitter: mean "
                   "|D2 out - D2 truth| per vertex and frame (mm). Baseline: "
                   "offset copy (mesh frames), ICT's shapes offset-copied "
                   "(weight frames).\n\n",
                   md));
}

}  // namespace

absl::Status RunEvalStream(const EvalStreamOptions& o) {
  ASSIGN_OR_RETURN(const BundleContents bundle, ReadBundle(o.model_path));
  ASSIGN_OR_RETURN(std::shared_ptr<const FaceModel> model,
                   FaceModel::Create(bundle));
  ASSIGN_OR_RETURN(SequenceSetup setup,
                   LoadSequenceSetup(bundle, o.data_dir, o.ict_dir, o.part,
                                     o.avatars, o.threads));
  const Performance performance = DrawPerformance(o.performance);
  std::cout << "performance: " << performance.weights.size() << " frames at "
            << performance.fps << " fps, performer " << setup.performer.id
            << ", " << setup.avatars.size() << " avatars ("
            << SplitPartName(o.part) << " subjects)\n";
  ASSIGN_OR_RETURN(
      const std::vector<Positions> clean,
      PerformFrames(*setup.synth, setup.performer.params,
                    setup.performer.params, performance, o.threads));
  const uint64_t seed = o.performance.seed;
  const std::vector<Positions> noisy = WithScanNoise(clean, o.noise_mm, seed);
  const Positions noisy_neutral =
      WithScanNoise({setup.performer.neutral}, o.noise_mm, seed + 1)[0];
  std::map<std::string, std::map<std::string, SequenceMeter>> meters;
  SequenceFiles files{&performance,     &model->template_mesh().triangles,
                      &setup.performer, &clean,
                      &noisy,           &noisy_neutral};
  std::vector<std::vector<Positions>> truths;
  // Weight frames need ICT's shapes among the model's classes.
  const std::vector<std::string>& classes = model->expressions();
  const bool arkit = std::all_of(
      IctExpressionNames().begin(), IctExpressionNames().end(),
      [&](const std::string& n) {
        return std::find(classes.begin(), classes.end(), n) != classes.end();
      });
  for (const SequenceSubject& avatar : setup.avatars) {
    ASSIGN_OR_RETURN(
        const std::vector<Positions> truth,
        PerformFrames(*setup.synth, avatar.params, setup.performer.params,
                      performance, o.threads));
    RETURN_IF_ERROR(ScoreMeshFrames(o, model, avatar, clean,
                                    setup.performer.neutral, truth,
                                    &meters["mesh_clean"]));
    RETURN_IF_ERROR(ScoreMeshFrames(o, model, avatar, noisy, noisy_neutral,
                                    truth, &meters["mesh_noisy"]));
    if (arkit) {
      RETURN_IF_ERROR(ScoreWeightFrames(o, model, *setup.synth, avatar,
                                        performance, truth,
                                        &meters["weights_clean"]));
    }
    std::cout << "  " << avatar.id << " done\n";
    if (!o.sequences_dir.empty()) truths.push_back(truth);
  }
  if (!o.sequences_dir.empty()) {
    for (size_t i = 0; i < truths.size(); ++i) {
      files.truth.emplace_back(setup.avatars[i].id, &truths[i]);
      files.avatars.push_back(&setup.avatars[i]);
    }
    RETURN_IF_ERROR(WriteSequences(files, o.sequences_dir, o.sequence_format));
    std::cout << "sequences written to " << o.sequences_dir << "\n";
  }
  json sequences = json::object();
  for (const auto& [sequence, m] : meters) sequences[sequence] = MetersJson(m);
  return WriteReport(o, setup, sequences);
}

}  // namespace facetune::trainer
