// Model bundles: one file holding everything a server needs to run a trained
// FaceTuneGAN generator, and nothing that needs gRPC.
//
// File layout (docs/bundle-format.md):
//   magic "FTBUNDLE" (8 bytes) | format version u32 | payload size u64 |
//   payload: a serialized facetune.bundle.v1.ModelBundle protobuf |
//   CRC-32 (zlib) u32 of everything before it. Little endian.
// Written atomically (temporary file + fsync + rename). A truncated, corrupt
// or foreign file is rejected with a message that says which.
//
// Thread-safety: functions are reentrant.
#ifndef FACETUNE_CORE_MODEL_BUNDLE_H_
#define FACETUNE_CORE_MODEL_BUNDLE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

inline constexpr uint32_t kBundleFormatVersion = 1;
// The format version of bundles whose generator weights hold float16
// tensors (BundleContents::float16_tensors): a reader that did not know it
// would load them into float32 tensors and fail at inference. This build
// reads both.
inline constexpr uint32_t kBundleFormatVersionHalfWeights = 2;
// The format version of compressed bundles (BundleContents::compressed):
// the payload is one .xz stream of the serialized ModelBundle, whose
// generator_weights are stored in 4-byte planes (core/util/compression.h).
// Lossless; a reader of versions 1 and 2 would not recognize the payload.
inline constexpr uint32_t kBundleFormatVersionCompressed = 3;

// Architecture of the generator, enough to rebuild it before loading weights.
struct BundleArchitecture {
  std::vector<int64_t> channels = {32, 32, 32, 64};  // per level
  int64_t content_dim = 4;
  int64_t style_dim = 4;
  int64_t hidden = 128;
  std::vector<int64_t> mapping = {128, 128, 16};  // style -> AdaIN MLP
  int32_t spiral_length = 9;
  int32_t spiral_dilation = 1;
  int32_t hierarchy_levels = 4;
  int32_t hierarchy_factor = 4;
  bool linear_path = false;           // GeneratorOptions::linear_path
  bool identity_frames = false;       // GeneratorOptions::identity_frames
  int32_t identity_frames_level = 1;  // 0 .. hierarchy_levels
  bool residual = false;              // GeneratorOptions::residual
};

// The subject split a model was trained under (bundle.proto DataSplit).
struct BundleSplit {
  double test_fraction = 0;
  double val_fraction = 0;
  uint64_t seed = 0;
  // Subject ids, each part sorted; disjoint.
  std::vector<std::string> train_subjects;
  std::vector<std::string> val_subjects;
  std::vector<std::string> test_subjects;
  std::string dataset_fingerprint;  // DatasetFingerprint, non-empty
};

struct BundleContents {
  std::string name;     // model name, e.g. "ict-coupled"
  int64_t version = 1;  // model version (>= 1)
  BundleArchitecture architecture;
  Mesh template_mesh;     // topology and reference positions, mm
  std::string hierarchy;  // core/topology SerializeHierarchy bytes
  // [levels + 1] SerializeSpirals bytes, level 0 (the template) first.
  std::vector<std::string> level_spirals;
  Positions mean;                        // [V, 3] float32 mm, normalization
  Positions std;                         // [V, 3] float32 mm
  std::vector<std::string> expressions;  // class names; [neutral] is neutral
  int32_t neutral_expression = 0;
  std::vector<std::vector<float>> class_styles;  // [classes][style_dim]
  std::string generator_weights;  // torch::save of the Generator module
  // Names (named_parameters, named_buffers) of the generator tensors stored as
  // float16 in generator_weights, the rest float32; FaceModel::Create turns
  // them back into float32. Empty: all float32 (core/model/weight_precision.h
  // makes such bundles).
  std::vector<std::string> float16_tensors;
  // GenerateRig's per-class support: round(255 w) with w in [0, 1] the part
  // of class k's change kept at vertex v, [classes * V] row-major
  // (ClassSupportWeights, core/data/dataset.h). Empty: keep everything.
  std::vector<uint8_t> class_support;
  std::string training_config_json;  // the config the model was trained with
  std::string evaluation_json;       // evaluation summary (report.json)
  // The training split; none in bundles written before it was stored.
  std::optional<BundleSplit> split;
  // Written (and read back) as format version 3, compressed: ~30% fewer
  // bytes for the shipped models, ~10 s more to write (xz, one core) and
  // ~0.5 s more to read (docs/bundle-format.md). `facetune-train compact
  // --compress` sets it; training writes uncompressed bundles.
  bool compressed = false;
};

// Serializes and writes `contents` to `path` atomically.
absl::Status WriteBundle(const std::string& path,
                         const BundleContents& contents);

// Reads and verifies a bundle: NotFound (no file), DataLoss (truncated,
// checksum mismatch, a compressed payload that does not decompress),
// InvalidArgument (not a bundle, unsupported format
// version, inconsistent sizes such as mean rows != template vertices).
absl::StatusOr<BundleContents> ReadBundle(const std::string& path);

// The same on bytes (for tests and in-memory use).
absl::StatusOr<std::string> SerializeBundle(const BundleContents& contents);
absl::StatusOr<BundleContents> ParseBundle(const std::string& bytes);

// The consistency checks SerializeBundle and ParseBundle apply (and
// FaceModel::Create): InvalidArgument naming the first problem, e.g. mean or
// std rows != template vertices, std not finite and > 0, class_styles count
// != expressions, a class style's size != style_dim, neutral index out of
// range, spiral sets != hierarchy_levels + 1, duplicate or empty expression
// names, empty name, hierarchy or weights, version < 1, a bad architecture,
// a split with a fraction outside [0, 1], an empty or repeated subject id or
// no dataset fingerprint.
// It does not decode the hierarchy, spirals or weights (Create does).
absl::Status ValidateBundle(const BundleContents& contents);

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_BUNDLE_H_
