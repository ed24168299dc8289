// Face datasets with known identity and expression: the in-memory form, the
// FaceScape and CoMA loaders, subject-level splits and per-vertex statistics.
//
// Every sample of a Dataset has the topology of `Dataset::topology` (same
// vertex count and triangles): loaders check each mesh and reject a dataset
// that mixes topologies. Positions are millimetres.
// Thread-safety: a loaded Dataset is immutable; loaders are reentrant.
#ifndef FACETUNE_CORE_DATA_DATASET_H_
#define FACETUNE_CORE_DATA_DATASET_H_

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

// FaceScape's 20 expressions, in its file order (file k is 1-based: k_name).
inline constexpr std::array<std::string_view, 20> kFaceScapeExpressions = {
    "neutral",       "smile",      "mouth_stretch", "anger",
    "jaw_left",      "jaw_right",  "jaw_forward",   "mouth_left",
    "mouth_right",   "dimpler",    "chin_raiser",   "lip_puckerer",
    "lip_funneler",  "sadness",    "lip_roll",      "grin",
    "cheek_blowing", "eye_closed", "brow_raiser",   "brow_lower"};

struct FaceSample {
  int subject = 0;      // index into Dataset::subjects
  int expression = 0;   // index into Dataset::expressions; 0 is neutral
  int frame = -1;       // source frame number (CoMA); -1 when not a sequence
  Positions positions;  // [V, 3] float32, mm
};

struct Dataset {
  Mesh topology;                         // triangles; positions of 1st sample
  std::vector<std::string> subjects;     // subject ids, sorted
  std::vector<std::string> expressions;  // class names; [0] == "neutral"
  std::vector<FaceSample> samples;  // sorted by (subject, expression, frame)

  // Index of the first sample of (subject, expression), or -1.
  int Find(int subject, int expression) const;
  // Indices of all samples of these subjects.
  std::vector<int> SamplesOf(const std::vector<int>& subjects) const;
};

// Called with a human-readable warning (a skipped file, say).
using WarningCallback = std::function<void(const std::string&)>;

struct FaceScapeOptions {
  // When set, every mesh must have this topology; otherwise the first mesh
  // read defines it.
  const Mesh* topology = nullptr;
  int threads = 2;       // reader threads
  WarningCallback warn;  // default: print to stderr
};

// The classes of a dataset in FaceScape layout, read from its file names
// <root>/<subject>/models_reg/<k>_<name>.obj (k = 1, 2, ...; FaceScape's own
// 20 are kFaceScapeExpressions, the ICT shape set's 54 are "neutral" and
// ICT's 53 blendshape names): names[k - 1] is class k. Other files are
// ignored. NotFound without subjects; InvalidArgument when two subjects
// name a class differently, a number has no file in any subject, or class 1
// is not "neutral".
absl::StatusOr<std::vector<std::string>> ListFaceScapeClasses(
    const std::string& root);

// Reads <root>/<subject>/models_reg/<k>_<expression>.obj for the classes of
// ListFaceScapeClasses(root). Missing files are skipped with a warning; a
// subject without a neutral is skipped with a warning. NotFound if root has
// no subject with a models_reg folder; InvalidArgument (naming the file) for
// a mesh that does not parse or has another topology, and for the class
// list's errors.
absl::StatusOr<Dataset> LoadFaceScape(const std::string& root,
                                      const FaceScapeOptions& options = {});

struct ComaOptions {
  const Mesh* topology = nullptr;
  int frames_each_side = 10;  // frames kept on each side of the apex
  int threads = 2;
  WarningCallback warn;
};

// Reads <root>/<subject>/<expression>/<expression>.NNNNNN.ply with the
// FaceTuneGAN paper's frame selection. Per subject, sequences sorted by name:
// the first frame of each sequence is a neutral sample of that subject; in
// each sequence the apex is the frame farthest (AVD) from its first frame,
// and the apex plus `frames_each_side` frames on each side (clipped to the
// sequence, never the first frame) are samples of that expression. Classes:
// "neutral" then the sequence names, sorted.
absl::StatusOr<Dataset> LoadComa(const std::string& root,
                                 const ComaOptions& options = {});

struct Split {
  std::vector<int> train_subjects;  // sorted subject indices
  std::vector<int> val_subjects;    // sorted; validation (model selection)
  std::vector<int> test_subjects;   // sorted; the three are disjoint
};

// Subject-level split: round(test_fraction * subjects) subjects (at least 1
// when there are 2 or more) drawn with a fixed seed go to test. No
// validation part.
Split SplitBySubject(const Dataset& dataset, double test_fraction,
                     uint64_t seed);

// Train / validation / test by subject. The test part is exactly the one of
// SplitBySubject(dataset, test_fraction, seed) (the same shuffle, its first
// subjects), whatever val_fraction; validation takes the next
// round(val_fraction * subjects) subjects of that shuffle (at least 2 when
// val_fraction > 0: a transfer triplet needs two), never the last training
// subject; the rest train. Deterministic.
Split SplitBySubject(const Dataset& dataset, double test_fraction,
                     double val_fraction, uint64_t seed);

// A fingerprint of a dataset's contents, 16 lowercase hex digits: a 64-bit
// hash (FNV-1a over 8-byte words, then a splitmix64 finalizer; not
// cryptographic) of the subject ids, the class names, the triangles and
// every sample's subject, class, frame and float32 positions, in the
// dataset's sorted order. The same files give the same fingerprint on every
// run and machine; any changed coordinate, subject, class or file set gives
// another. It needs no file access (the loaded dataset), and costs one
// word-wise pass over the positions (0.1-0.2 s for the 530 MB of 330
// subjects x 20 ICT meshes on the 2-core machine; loading them takes far
// longer).
std::string DatasetFingerprint(const Dataset& dataset);

struct VertexStats {
  Positions mean;  // [V, 3] float32, mm
  Positions std;   // [V, 3] float32, mm, floored at `min_std`
};

// Per-vertex, per-coordinate mean and standard deviation over the samples of
// `subjects` (the training split). InvalidArgument if there are none.
absl::StatusOr<VertexStats> ComputeVertexStats(const Dataset& dataset,
                                               const std::vector<int>& subjects,
                                               float min_std = 1e-4f);

// The threshold of ClassSupportWeights: the rig benchmark's support (a
// shape's support is where it moves a vertex by more than 0.1 mm).
inline constexpr float kClassSupportMm = 0.1f;

// Where each class moves the face, as the per-vertex weights a generated rig
// keeps of that class's change (FaceModel::GenerateRig): w_kv = min(1, m_kv
// / support_mm), m_kv the mean over `subjects` (those with a neutral and a
// sample of class k; each subject's first sample of k) of |x_k,v - x_n,v|,
// stored as round(255 w), [classes * V] row-major in class order. The
// neutral class, and a class no subject has, keep everything (255). So
// vertices a class never moves in training stay exactly still in its rig
// shape, instead of carrying the network's small changes everywhere.
// Empty for a dataset without neutral samples among `subjects`.
std::vector<uint8_t> ClassSupportWeights(const Dataset& dataset,
                                         const std::vector<int>& subjects,
                                         float support_mm = kClassSupportMm);

}  // namespace facetune

#endif  // FACETUNE_CORE_DATA_DATASET_H_
