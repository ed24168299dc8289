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
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/mesh.h"

namespace facetune {

inline constexpr uint32_t kBundleFormatVersion = 1;

// Architecture of the generator, enough to rebuild it before loading weights.
struct BundleArchitecture {
  std::vector<int64_t> channels;   // per level, e.g. {32, 32, 32, 64}
  int64_t content_dim = 4;
  int64_t style_dim = 4;
  int64_t hidden = 128;
  std::vector<int64_t> mapping;    // e.g. {128, 128, 16}
  int32_t spiral_length = 9;
  int32_t spiral_dilation = 1;
  int32_t hierarchy_levels = 4;
  int32_t hierarchy_factor = 4;
};

struct BundleContents {
  std::string name;                 // model name, e.g. "ict-coupled"
  int64_t version = 1;              // model version (>= 1)
  BundleArchitecture architecture;
  Mesh template_mesh;               // topology and reference positions, mm
  std::string hierarchy;            // core/topology SerializeHierarchy bytes
  std::vector<std::string> level_spirals;  // [levels + 1] SerializeSpirals bytes
  Positions mean;                   // [V, 3] float32 mm, normalization
  Positions std;                    // [V, 3] float32 mm
  std::vector<std::string> expressions;   // class names; [neutral] is neutral
  int32_t neutral_expression = 0;
  std::vector<std::vector<float>> class_styles;  // [classes][style_dim]
  std::string generator_weights;    // torch::save of the Generator module
  std::string training_config_json; // the config the model was trained with
  std::string evaluation_json;      // evaluation summary (report.json)
};

// Serializes and writes `contents` to `path` atomically.
absl::Status WriteBundle(const std::string& path, const BundleContents& contents);

// Reads and verifies a bundle: NotFound (no file), DataLoss (truncated,
// checksum mismatch), InvalidArgument (not a bundle, unsupported format
// version, inconsistent sizes such as mean rows != template vertices).
absl::StatusOr<BundleContents> ReadBundle(const std::string& path);

// The same on bytes (for tests and in-memory use).
absl::StatusOr<std::string> SerializeBundle(const BundleContents& contents);
absl::StatusOr<BundleContents> ParseBundle(const std::string& bytes);

}  // namespace facetune

#endif  // FACETUNE_CORE_MODEL_BUNDLE_H_
