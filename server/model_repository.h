// ModelRepository: every model bundle of a Triton-like directory, loaded into
// immutable, ref-counted FaceModels, with hot reload.
//
// Layout (see server/README.md):
//
//   <root>/<name>/<version>/model.ftb
//
// <name> is the model name clients send (ModelRef.name); <version> is a
// positive decimal integer (1, 2, 10; "01", "0", "v1" are ignored with a log
// line). The directory name and version win over the ones stored inside the
// bundle (a mismatch is logged), so a publisher can copy a bundle to a new
// version directory without rewriting it.
//
// Snapshots: the loaded models live in an immutable map behind one
// shared_ptr. Readers copy the shared_ptr (under a mutex held for a pointer
// copy only) and keep their FaceModel alive for as long as they hold it, so a
// reload never fails an in-flight request. Reload() builds new and changed
// bundles aside, unlocked, then swaps the pointer. A bundle that fails to load
// is logged and skipped; on reload a version that fails keeps its previously
// loaded model if the old file is gone or broken mid-write. A failure is
// logged, reported (SetOnLoadFailure) and listed (failures()) once per change
// of the file: the bundle is tried again only when its identity (device,
// inode, size, nanosecond mtime) changes, so that a replacement copied with
// `cp -p` or renamed into place counts as a change.
//
// Thread-safety: every method may be called from any thread.
#ifndef FACETUNE_SERVER_MODEL_REPOSITORY_H_
#define FACETUNE_SERVER_MODEL_REPOSITORY_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/face_model.h"

namespace facetune::server {

inline constexpr char kBundleFileName[] = "model.ftb";

struct ModelRepositoryOptions {
  // The repository directory. Required; must exist (an empty one is fine).
  std::string root;
  // Hot reload: a background thread calls Reload() every poll_interval.
  // Zero (the default) disables the thread; call Reload() yourself.
  std::chrono::milliseconds poll_interval{0};
};

// What identifies the contents of a bundle file between two rescans.
struct FileIdentity {
  uint64_t device = 0;
  uint64_t inode = 0;
  int64_t size = 0;
  int64_t mtime_ns = 0;
  friend bool operator==(const FileIdentity& a, const FileIdentity& b) {
    return a.device == b.device && a.inode == b.inode && a.size == b.size &&
           a.mtime_ns == b.mtime_ns;
  }
};

// One loaded model version.
struct LoadedModel {
  std::string name;
  int64_t version = 0;
  std::string path;  // the bundle file
  std::shared_ptr<const FaceModel> model;
  // The bundle's training config and evaluation summary (JSON text), for
  // ModelInfo.metadata.
  std::string training_config_json;
  std::string evaluation_json;
  // The template as GetModel returns it: a full Draco mesh (edgebreaker +
  // vertex-index attribute, 15 bits, with trailer), encoded once at load.
  std::string template_draco;
  // The template as GetModel's template_glb: binary glTF in template vertex
  // order, float32 metres (core/data/rig_export.h), encoded once at load.
  std::string template_glb;
  double load_seconds = 0;  // read + FaceModel::Create + template encoding
  // File identity when loaded; a change triggers a rebuild on Reload().
  FileIdentity file;
};

// A model version whose bundle is not served: it failed to load, or its
// version directory has no bundle.
struct ModelLoadFailure {
  std::string name;
  int64_t version = 0;
  std::string path;               // the bundle file
  absl::Status status = {};       // why
  FileIdentity file = {};         // of the file that failed (zeros: missing)
  bool serving_previous = false;  // an earlier load of the version is kept
};

// What one Reload() did.
struct ReloadReport {
  int loaded = 0;         // new or changed versions built
  int unchanged = 0;      // kept as they were
  int removed = 0;        // no longer on disk, dropped
  int failed = 0;         // failed to load now, skipped (logged once)
  int still_failing = 0;  // failed before, file unchanged: not tried again
};

class ModelRepository {
 public:
  // name -> version -> model, immutable once published.
  using Snapshot =
      std::map<std::string,
               std::map<int64_t, std::shared_ptr<const LoadedModel>>>;

  // Scans and loads `options.root` once (bundles that fail are logged and
  // skipped) and starts the poll thread if asked for. InvalidArgument for an
  // empty root, NotFound when it is not a directory.
  static absl::StatusOr<std::unique_ptr<ModelRepository>> Create(
      const ModelRepositoryOptions& options);
  ~ModelRepository();  // stops the poll thread

  ModelRepository(const ModelRepository&) = delete;
  ModelRepository& operator=(const ModelRepository&) = delete;

  // The model `name` at `version` (0 = the newest loaded). InvalidArgument
  // for an empty name or a negative version, NotFound naming what exists.
  absl::StatusOr<std::shared_ptr<const LoadedModel>> Get(
      const std::string& name, int64_t version = 0) const;

  // The current snapshot (never null).
  std::shared_ptr<const Snapshot> snapshot() const;
  // Number of loaded model versions.
  int size() const;
  // The versions that are not served as they are on disk, sorted by name and
  // version (never null).
  std::shared_ptr<const std::vector<ModelLoadFailure>> failures() const;

  // Rescans the root: builds new and changed bundles aside, then swaps the
  // snapshot. Serialized with other Reload() calls. Fails only when the root
  // cannot be listed (the current snapshot is then kept).
  absl::StatusOr<ReloadReport> Reload();

  // Called after every snapshot swap (and once after the first load) with the
  // new snapshot, e.g. to update health. Set before the poll thread runs
  // anything relevant; called on the thread that reloaded.
  void SetOnSwap(std::function<void(const Snapshot&)> on_swap);
  // Called once for each new failure (not again while the file stays the
  // same), on the thread that reloaded.
  void SetOnLoadFailure(
      std::function<void(const ModelLoadFailure&)> on_load_failure);

  // Stops the poll thread (idempotent).
  void Stop();

 private:
  explicit ModelRepository(ModelRepositoryOptions options);
  void PollLoop();

  const ModelRepositoryOptions options_;
  mutable std::mutex mu_;  // guards current_, failures_ and the callbacks
  std::shared_ptr<const Snapshot> current_;
  std::shared_ptr<const std::vector<ModelLoadFailure>> failures_;
  std::function<void(const Snapshot&)> on_swap_;
  std::function<void(const ModelLoadFailure&)> on_load_failure_;
  std::mutex reload_mu_;  // serializes Reload(); guards failures_by_key_
  std::map<std::pair<std::string, int64_t>, ModelLoadFailure> failures_by_key_;

  std::mutex stop_mu_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread poller_;
};

}  // namespace facetune::server

#endif  // FACETUNE_SERVER_MODEL_REPOSITORY_H_
