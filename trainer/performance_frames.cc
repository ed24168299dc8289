#include "trainer/performance_frames.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <thread>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/data/arkit_names.h"
#include "core/data/scan_noise.h"
#include "core/mesh/mesh_io.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {

absl::StatusOr<int> SubjectNumber(const std::string& id) {
  int n = 0;
  if (id.rfind("subject_", 0) != 0 || !absl::SimpleAtoi(id.substr(8), &n)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "split subject '", id, "' is not subject_NNN of the generator"));
  }
  return n;
}

}  // namespace

absl::StatusOr<SequenceSetup> LoadSequenceSetup(const BundleContents& bundle,
                                                const std::string& data_dir,
                                                const std::string& ict_dir,
                                                SplitPart part, int avatars,
                                                int threads) {
  if (!bundle.split.has_value()) {
    return absl::InvalidArgumentError(
        "the bundle stores no split: its held-out subjects are unknown");
  }
  const std::vector<std::string>& ids = part == SplitPart::kTest
                                            ? bundle.split->test_subjects
                                            : bundle.split->val_subjects;
  if (static_cast<int>(ids.size()) < avatars + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the split's part has ", ids.size(), " subjects; a performer and ",
        avatars, " avatars need ", avatars + 1));
  }
  ASSIGN_OR_RETURN(const std::string meta,
                   ReadFileToString(data_dir + "/metadata.json"));
  ASSIGN_OR_RETURN(SynthOptions synth_options, SynthOptionsFromMetadata(meta));
  synth_options.threads = threads;
  synth_options.noise_mm = 0;  // frames get their own noise
  ASSIGN_OR_RETURN(IctModel ict, LoadIctModel(ict_dir, threads));
  ASSIGN_OR_RETURN(IctSynth synth,
                   IctSynth::Create(std::move(ict), synth_options));
  SequenceSetup setup;
  setup.synth = std::make_unique<IctSynth>(std::move(synth));
  for (int i = 0; i <= avatars; ++i) {
    ASSIGN_OR_RETURN(const int n, SubjectNumber(ids[i]));
    SequenceSubject s;
    s.id = ids[i];
    s.params = setup.synth->DrawSubject(n);
    s.neutral = setup.synth->Identity(s.params);
    if (i == 0) {
      setup.performer = std::move(s);
    } else {
      setup.avatars.push_back(std::move(s));
    }
  }
  return setup;
}

absl::StatusOr<std::vector<Positions>> PerformFrames(
    const IctSynth& synth, const SubjectParams& subject,
    const SubjectParams& style, const Performance& performance, int threads) {
  const size_t n = performance.weights.size();
  std::vector<Positions> frames(n);
  std::vector<absl::Status> status(threads);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      for (size_t f = t; f < n; f += threads) {
        absl::StatusOr<Positions> face = synth.Blend(
            subject, style,
            IctWeightsOfArkit(performance.names, performance.weights[f],
                              synth.model().blendshape_names));
        if (!face.ok()) {
          status[t] = face.status();
          return;
        }
        frames[f] = *std::move(face);
      }
    });
  }
  for (std::thread& t : pool) t.join();
  for (const absl::Status& s : status) RETURN_IF_ERROR(s);
  return frames;
}

std::vector<Positions> WithScanNoise(std::vector<Positions> faces,
                                     double noise_mm, uint64_t seed) {
  SynthOptions o;
  o.noise_mm = noise_mm;
  const ScanNoiseOptions noise = IctScanNoise(o);
  for (size_t i = 0; i < faces.size(); ++i) {
    AddScanNoise(noise, ScanNoiseSeed(seed, 0, static_cast<int>(i)), &faces[i]);
  }
  return faces;
}

namespace {

absl::Status WriteFaces(const std::vector<Positions>& faces,
                        const Triangles& triangles, const std::string& dir,
                        const std::string& ext) {
  std::filesystem::create_directories(dir);
  for (size_t f = 0; f < faces.size(); ++f) {
    RETURN_IF_ERROR(WriteMesh(absl::StrFormat("%s/frame_%06d.%s", dir, f, ext),
                              Mesh{faces[f], triangles}));
  }
  return absl::OkStatus();
}

std::string LiveLinkCsv(const Performance& p) {
  std::string csv = "Timecode,BlendShapeCount";
  for (const std::string& n : ArkitBlendshapeNames()) {
    csv += absl::StrCat(",", std::string(1, std::toupper(n[0])), n.substr(1));
  }
  for (const char* r :
       {"HeadYaw", "HeadPitch", "HeadRoll", "LeftEyeYaw", "LeftEyePitch",
        "LeftEyeRoll", "RightEyeYaw", "RightEyePitch", "RightEyeRoll"}) {
    csv += absl::StrCat(",", r);
  }
  csv += "\n";
  const int per_second = std::max(1, static_cast<int>(std::lround(p.fps)));
  for (size_t f = 0; f < p.weights.size(); ++f) {
    const int s = static_cast<int>(f) / per_second;
    csv += absl::StrFormat("%02d:%02d:%02d:%02d.000,%d", s / 3600, s / 60 % 60,
                           s % 60, static_cast<int>(f) % per_second,
                           static_cast<int>(ArkitBlendshapeNames().size()));
    for (const std::string& n : ArkitBlendshapeNames()) {
      const auto it = std::find(p.names.begin(), p.names.end(), n);
      const float w =
          it == p.names.end() ? 0.0f : p.weights[f][it - p.names.begin()];
      csv += absl::StrFormat(",%.6f", w);
    }
    csv += ",0,0,0,0,0,0,0,0,0\n";
  }
  return csv;
}

}  // namespace

absl::Status WriteSequences(const SequenceFiles& s, const std::string& dir,
                            const std::string& ext) {
  const Triangles& t = *s.triangles;
  const std::string performer = dir + "/performer";
  std::filesystem::create_directories(performer);
  RETURN_IF_ERROR(WriteMesh(absl::StrCat(performer, "/neutral.", ext),
                            Mesh{s.performer->neutral, t}));
  RETURN_IF_ERROR(WriteFaces(*s.clean, t, performer + "/clean", ext));
  if (s.noisy != nullptr && !s.noisy->empty()) {
    RETURN_IF_ERROR(WriteMesh(absl::StrCat(performer, "/noisy_neutral.", ext),
                              Mesh{*s.noisy_neutral, t}));
    RETURN_IF_ERROR(WriteFaces(*s.noisy, t, performer + "/noisy", ext));
  }
  for (size_t i = 0; i < s.avatars.size(); ++i) {
    const std::string a = absl::StrCat(dir, "/", s.avatars[i]->id);
    std::filesystem::create_directories(a);
    RETURN_IF_ERROR(WriteMesh(absl::StrCat(a, "/neutral.", ext),
                              Mesh{s.avatars[i]->neutral, t}));
    RETURN_IF_ERROR(WriteFaces(*s.truth[i].second, t, a + "/truth", ext));
  }
  return WriteFileAtomically(dir + "/take.csv", LiveLinkCsv(*s.performance));
}

}  // namespace facetune::trainer
