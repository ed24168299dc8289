// The streaming benchmark's sequences (docs/benchmarks.md "Streams"): a
// synthetic performance (core/data/performance.h) made by one held-out
// subject of an ict-coupled dataset's generator (the performer) and the
// ground truth of the same performance on other held-out subjects (the
// avatars), frame by frame. The truth of an avatar is the generator's blend
// of the performance's weights on the avatar's face with the performer's
// own style (intensity and asymmetry): the performance, on another
// morphology. Noisy sequences add independent scan noise
// (core/data/scan_noise.h) to every performer frame and to the performer's
// neutral; avatars and truth stay clean.
#ifndef FACETUNE_TRAINER_PERFORMANCE_FRAMES_H_
#define FACETUNE_TRAINER_PERFORMANCE_FRAMES_H_

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/data/ict_synth.h"
#include "core/data/performance.h"
#include "core/mesh/mesh.h"
#include "core/model/bundle.h"
#include "trainer/split_options.h"

namespace facetune::trainer {

struct SequenceSubject {
  std::string id;  // subject_NNN
  SubjectParams params;
  Positions neutral;  // [V, 3] mm, clean
};

// The generator of the dataset at data_dir (its metadata.json) and the
// subjects of `part` of the bundle's stored split: the first is the
// performer, the next `avatars` the avatars. InvalidArgument without a
// stored split or with too few subjects in it.
struct SequenceSetup {
  std::unique_ptr<IctSynth> synth;
  SequenceSubject performer;
  std::vector<SequenceSubject> avatars;
};
absl::StatusOr<SequenceSetup> LoadSequenceSetup(const BundleContents& bundle,
                                                const std::string& data_dir,
                                                const std::string& ict_dir,
                                                SplitPart part, int avatars,
                                                int threads);

// `subject` performing `performance` with `style`'s intensity and
// asymmetry: one face per frame, [V, 3] mm, computed on `threads` threads.
absl::StatusOr<std::vector<Positions>> PerformFrames(
    const IctSynth& synth, const SubjectParams& subject,
    const SubjectParams& style, const Performance& performance, int threads);

// Scan noise of sd `noise_mm` (IctScanNoise's proportions) on each face,
// seeded by (seed, i).
std::vector<Positions> WithScanNoise(std::vector<Positions> faces,
                                     double noise_mm, uint64_t seed);

// Writes a sequence set under `dir` for the CLI, the load generator and
// other tools: performer/neutral.EXT, performer/clean/frame_NNNNNN.EXT,
// performer/noisy/... (when `noisy` is not empty, with noisy_neutral.EXT),
// <avatar id>/neutral.EXT and <avatar id>/truth/frame_NNNNNN.EXT per
// avatar, and take.csv: the performance as Live Link Face records it
// (Timecode HH:MM:SS:FF.mmm, BlendShapeCount, ARKit's 52 weights in
// PascalCase, tongueOut 0, 9 rotations 0). `ext`: any mesh format
// (core/mesh/mesh_io.h), with the template's triangles.
struct SequenceFiles {
  const Performance* performance;
  const Triangles* triangles;
  const SequenceSubject* performer;
  const std::vector<Positions>* clean;
  const std::vector<Positions>* noisy;  // may be empty
  const Positions* noisy_neutral;       // with noisy
  std::vector<std::pair<std::string, const std::vector<Positions>*>> truth;
  std::vector<const SequenceSubject*> avatars;
};
absl::Status WriteSequences(const SequenceFiles& files, const std::string& dir,
                            const std::string& ext);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_PERFORMANCE_FRAMES_H_
