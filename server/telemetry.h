// Telemetry: what FaceTuneService and Server report about their work, as a
// small interface so that the service neither owns nor names a telemetry
// library (PrometheusTelemetry in server/prometheus_telemetry.h implements it;
// tests may record calls). No registry is global: main() builds one
// PrometheusTelemetry and passes it down.
//
// Thread-safety: implementations must accept calls from any thread at once.
#ifndef FACETUNE_SERVER_TELEMETRY_H_
#define FACETUNE_SERVER_TELEMETRY_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "server/model_repository.h"

namespace facetune::server {

enum class CodecOp { kDecode, kEncode };

class Telemetry {
 public:
  virtual ~Telemetry() = default;

  // An in-flight slot was taken (+1) or given back (-1).
  virtual void AddInflight(int delta) = 0;
  // One facetune.v1.FaceTune call (`rpc` is the method name, e.g.
  // "Transfer") finished with `code` after `seconds` (handler entry to
  // Finish; rejected calls included), having received `mesh_bytes_in` bytes
  // of Draco meshes to decode and sent `mesh_bytes_out`.
  virtual void CallFinished(absl::string_view rpc, absl::StatusCode code,
                            double seconds, int64_t mesh_bytes_in,
                            int64_t mesh_bytes_out) = 0;
  // One Draco mesh decoded or encoded in `seconds` (failures included).
  virtual void CodecTime(CodecOp op, double seconds) = 0;
  // The model computation of one `rpc` call (the FaceModel method alone, no
  // decoding or encoding) took `seconds` (failures included).
  virtual void ModelTime(absl::string_view rpc, double seconds) = 0;
  // The models loaded now: called once when the server starts and after
  // every repository swap.
  virtual void ModelsLoaded(const ModelRepository::Snapshot& snapshot) = 0;
  // A model version's bundle failed to load (once per change of the file;
  // ModelRepository::SetOnLoadFailure).
  virtual void ModelLoadFailed(const std::string& name, int64_t version) = 0;
};

// Does nothing: the service's default.
class NoTelemetry final : public Telemetry {
 public:
  void AddInflight(int) override {}
  void CallFinished(absl::string_view, absl::StatusCode, double, int64_t,
                    int64_t) override {}
  void CodecTime(CodecOp, double) override {}
  void ModelTime(absl::string_view, double) override {}
  void ModelsLoaded(const ModelRepository::Snapshot&) override {}
  void ModelLoadFailed(const std::string&, int64_t) override {}
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_TELEMETRY_H_
