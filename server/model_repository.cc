#include "server/model_repository.h"

#include <glog/logging.h>
#include <sys/stat.h>

#include <filesystem>
#include <system_error>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/data/rig_export.h"
#include "core/mesh/draco_codec.h"
#include "core/model/bundle.h"

namespace facetune::server {
namespace {

namespace fs = std::filesystem;

// A positive decimal integer without a leading zero or sign.
bool ParseVersion(const std::string& s, int64_t* out) {
  if (s.empty() || s[0] == '0') return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return absl::SimpleAtoi(s, out) && *out > 0;
}

using FileId = FileIdentity;

bool StatFile(const std::string& path, FileId* id) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  id->device = static_cast<uint64_t>(st.st_dev);
  id->inode = static_cast<uint64_t>(st.st_ino);
  id->size = static_cast<int64_t>(st.st_size);
  id->mtime_ns =
      static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  return true;
}

absl::StatusOr<std::shared_ptr<const LoadedModel>> LoadOne(
    const std::string& name, int64_t version, const std::string& path,
    const FileId& id) {
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<BundleContents> bundle = ReadBundle(path);
  if (!bundle.ok()) return bundle.status();
  if (bundle->name != name || bundle->version != version) {
    LOG(INFO) << "model " << name << " v" << version << ": bundle " << path
              << " calls itself " << bundle->name << " v" << bundle->version
              << "; serving it as " << name << " v" << version
              << " (the directory names win)";
  }
  bundle->name = name;
  bundle->version = version;
  absl::StatusOr<std::shared_ptr<const FaceModel>> model =
      FaceModel::Create(*bundle);
  if (!model.ok()) return model.status();
  DracoEncodeOptions template_encoding;  // edgebreaker, 15 bits, trailer
  absl::StatusOr<std::string> template_draco =
      EncodeDraco((*model)->template_mesh(), template_encoding);
  if (!template_draco.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "encoding the template: ", template_draco.status().message()));
  }
  RigExportOptions glb_options;
  glb_options.quantize = false;  // the template's positions exactly
  absl::StatusOr<std::string> template_glb =
      ExportRigGlb({"neutral"}, {(*model)->template_mesh().positions},
                   (*model)->template_mesh().triangles, glb_options);
  if (!template_glb.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the template as glTF: ", template_glb.status().message()));
  }
  auto loaded = std::make_shared<LoadedModel>();
  loaded->template_draco = *std::move(template_draco);
  loaded->template_glb = *std::move(template_glb);
  loaded->name = name;
  loaded->version = version;
  loaded->path = path;
  loaded->model = *std::move(model);
  loaded->training_config_json = std::move(bundle->training_config_json);
  loaded->evaluation_json = std::move(bundle->evaluation_json);
  loaded->file = id;
  loaded->load_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  return std::shared_ptr<const LoadedModel>(std::move(loaded));
}

using Snapshot = ModelRepository::Snapshot;

// The model `name` v`version` of `snapshot`, or null.
std::shared_ptr<const LoadedModel> FindIn(const Snapshot& snapshot,
                                          const std::string& name,
                                          int64_t version) {
  if (const auto n = snapshot.find(name); n != snapshot.end()) {
    if (const auto v = n->second.find(version); v != n->second.end()) {
      return v->second;
    }
  }
  return nullptr;
}

using FailureKey = std::pair<std::string, int64_t>;
using Failures = std::map<FailureKey, ModelLoadFailure>;

// One Reload()'s inputs (the published snapshot and failures) and outputs.
struct Scan {
  const Snapshot& old;
  const Failures& old_failures;
  Snapshot next = {};
  Failures failures = {};
  std::vector<ModelLoadFailure> new_failures = {};  // to report
  ReloadReport report = {};
};

// Records that `name` v`version` is not served as on disk, keeping a
// previous load if there is one; logged and reported only when new (another
// file, or another error).
void RecordFailure(ModelLoadFailure failure,
                   const std::shared_ptr<const LoadedModel>& previous,
                   Scan* scan) {
  const FailureKey key{failure.name, failure.version};
  failure.serving_previous = previous != nullptr;
  if (previous != nullptr) scan->next[failure.name][failure.version] = previous;
  const auto known = scan->old_failures.find(key);
  const bool repeated = known != scan->old_failures.end() &&
                        known->second.file == failure.file &&
                        known->second.status == failure.status;
  if (!repeated) {
    ++scan->report.failed;
    LOG(ERROR) << "model " << failure.name << " v" << failure.version << " ("
               << failure.path << ") "
               << (previous != nullptr ? "changed but failed to load, keeping "
                                         "the loaded one: "
                                       : "failed to load, skipped: ")
               << failure.status;
    scan->new_failures.push_back(failure);
  } else {
    ++scan->report.still_failing;
  }
  scan->failures[key] = std::move(failure);
}

// Puts model `name` v`version` (bundle at `path`) into the scan's snapshot:
// the previous load when the file is unchanged, else a fresh load; a file
// that failed before and is unchanged is not tried again.
void RefreshVersion(const std::string& name, int64_t version,
                    const std::string& path, Scan* scan) {
  const std::shared_ptr<const LoadedModel> previous =
      FindIn(scan->old, name, version);
  ModelLoadFailure failure{name, version, path};
  if (!StatFile(path, &failure.file)) {
    failure.file = FileId{};
    failure.status = absl::NotFoundError(absl::StrCat("no ", path));
    RecordFailure(std::move(failure), nullptr, scan);
    return;
  }
  if (previous != nullptr && previous->file == failure.file) {
    scan->next[name][version] = previous;
    ++scan->report.unchanged;
    return;
  }
  if (const auto known = scan->old_failures.find({name, version});
      known != scan->old_failures.end() && known->second.file == failure.file) {
    RecordFailure(known->second, previous, scan);
    return;
  }
  absl::StatusOr<std::shared_ptr<const LoadedModel>> loaded =
      LoadOne(name, version, path, failure.file);
  if (!loaded.ok()) {
    failure.status = loaded.status();
    RecordFailure(std::move(failure), previous, scan);
    return;
  }
  LOG(INFO) << (previous != nullptr ? "reloaded" : "loaded") << " model "
            << name << " v" << version << " from " << path << " in "
            << static_cast<int>((*loaded)->load_seconds * 1000) << " ms ("
            << (*loaded)->model->template_mesh().num_vertices() << " vertices, "
            << (*loaded)->model->expressions().size() << " expressions)";
  scan->next[name][version] = *std::move(loaded);
  ++scan->report.loaded;
}

// Refreshes every version directory of one <root>/<name> entry into `next`
// (entries that are not directories, or hidden, are ignored).
void ScanModelDirectory(const fs::directory_entry& name_dir, Scan* scan) {
  std::error_code e;
  if (!name_dir.is_directory(e)) return;
  const std::string name = name_dir.path().filename().string();
  if (name.empty() || name[0] == '.') return;
  fs::directory_iterator versions(name_dir.path(), e);
  if (e) {
    LOG(WARNING) << "cannot list " << name_dir.path() << ": " << e.message();
    return;
  }
  for (const fs::directory_entry& version_dir : versions) {
    if (!version_dir.is_directory(e)) continue;
    const std::string vname = version_dir.path().filename().string();
    int64_t version = 0;
    if (!ParseVersion(vname, &version)) {
      if (vname.empty() || vname[0] != '.') {
        LOG(WARNING) << "skipping " << version_dir.path()
                     << ": a version directory is a positive integer";
      }
      continue;
    }
    RefreshVersion(name, version,
                   (version_dir.path() / kBundleFileName).string(), scan);
  }
}

// Logs and counts the versions of `old` that `next` no longer has.
void CountRemoved(const Snapshot& old, const Snapshot& next,
                  ReloadReport* report) {
  for (const auto& [name, versions] : old) {
    for (const auto& [version, model] : versions) {
      const auto n = next.find(name);
      if (n == next.end() || n->second.count(version) == 0) {
        LOG(INFO) << "model " << name << " v" << version
                  << " is gone from the repository; unloaded";
        ++report->removed;
      }
    }
  }
}

// "; version 2 failed to load: ..." for the failures of `name` (at `version`
// unless it is 0), else "".
std::string FailureNote(const std::vector<ModelLoadFailure>& failures,
                        const std::string& name, int64_t version) {
  std::string note;
  for (const ModelLoadFailure& f : failures) {
    if (f.name != name || (version != 0 && f.version != version)) continue;
    absl::StrAppend(&note, "; version ", f.version,
                    " is not served as on disk: ", f.status.message());
  }
  return note;
}

}  // namespace

ModelRepository::ModelRepository(ModelRepositoryOptions options)
    : options_(std::move(options)),
      current_(std::make_shared<const Snapshot>()),
      failures_(std::make_shared<const std::vector<ModelLoadFailure>>()) {}

ModelRepository::~ModelRepository() { Stop(); }

absl::StatusOr<std::unique_ptr<ModelRepository>> ModelRepository::Create(
    const ModelRepositoryOptions& options) {
  if (options.root.empty()) {
    return absl::InvalidArgumentError("model repository: no directory given");
  }
  std::error_code ec;
  if (!fs::is_directory(options.root, ec)) {
    return absl::NotFoundError(
        absl::StrCat("model repository ", options.root, " is not a directory"));
  }
  if (options.poll_interval.count() < 0) {
    return absl::InvalidArgumentError(
        "model repository: negative poll interval");
  }
  std::unique_ptr<ModelRepository> repo(new ModelRepository(options));
  absl::StatusOr<ReloadReport> first = repo->Reload();
  if (!first.ok()) return first.status();
  if (options.poll_interval.count() > 0) {
    repo->poller_ = std::thread([r = repo.get()] { r->PollLoop(); });
  }
  return repo;
}

void ModelRepository::Stop() {
  {
    std::lock_guard<std::mutex> lock(stop_mu_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  if (poller_.joinable()) poller_.join();
}

void ModelRepository::PollLoop() {
  std::unique_lock<std::mutex> lock(stop_mu_);
  while (!stop_cv_.wait_for(lock, options_.poll_interval,
                            [this] { return stop_; })) {
    lock.unlock();
    absl::StatusOr<ReloadReport> r = Reload();
    if (!r.ok()) LOG(WARNING) << "model reload: " << r.status();
    lock.lock();
  }
}

std::shared_ptr<const ModelRepository::Snapshot> ModelRepository::snapshot()
    const {
  std::lock_guard<std::mutex> lock(mu_);
  return current_;
}

int ModelRepository::size() const {
  int n = 0;
  for (const auto& [name, versions] : *snapshot()) {
    n += static_cast<int>(versions.size());
  }
  return n;
}

void ModelRepository::SetOnSwap(std::function<void(const Snapshot&)> on_swap) {
  std::lock_guard<std::mutex> lock(mu_);
  on_swap_ = std::move(on_swap);
}

void ModelRepository::SetOnLoadFailure(
    std::function<void(const ModelLoadFailure&)> on_load_failure) {
  std::lock_guard<std::mutex> lock(mu_);
  on_load_failure_ = std::move(on_load_failure);
}

std::shared_ptr<const std::vector<ModelLoadFailure>> ModelRepository::failures()
    const {
  std::lock_guard<std::mutex> lock(mu_);
  return failures_;
}

absl::StatusOr<std::shared_ptr<const LoadedModel>> ModelRepository::Get(
    const std::string& name, int64_t version) const {
  if (name.empty()) {
    return absl::InvalidArgumentError("model.name is required");
  }
  if (version < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("model.version must be >= 0 (0 = newest), got ", version));
  }
  const std::shared_ptr<const Snapshot> snap = snapshot();
  const auto it = snap->find(name);
  if (it == snap->end() || it->second.empty()) {
    std::vector<std::string> names;
    for (const auto& [n, v] : *snap) names.push_back(n);
    return absl::NotFoundError(absl::StrCat(
        "unknown model '", name, "'; loaded: ",
        names.empty() ? std::string("none") : absl::StrJoin(names, ", "),
        FailureNote(*failures(), name, version)));
  }
  if (version == 0) return it->second.rbegin()->second;
  const auto v = it->second.find(version);
  if (v == it->second.end()) {
    std::vector<int64_t> versions;
    for (const auto& [n, m] : it->second) versions.push_back(n);
    return absl::NotFoundError(
        absl::StrCat("model '", name, "' has no version ", version,
                     "; loaded versions: ", absl::StrJoin(versions, ", "),
                     FailureNote(*failures(), name, version)));
  }
  return v->second;
}

absl::StatusOr<ReloadReport> ModelRepository::Reload() {
  std::lock_guard<std::mutex> reload_lock(reload_mu_);
  const std::shared_ptr<const Snapshot> old = snapshot();
  std::error_code ec;
  fs::directory_iterator names(options_.root, ec);
  if (ec) {
    return absl::UnavailableError(absl::StrCat(
        "cannot list model repository ", options_.root, ": ", ec.message()));
  }
  Scan scan{*old, failures_by_key_};
  for (const fs::directory_entry& name_dir : names) {
    ScanModelDirectory(name_dir, &scan);
  }
  CountRemoved(*old, scan.next, &scan.report);
  auto next = std::make_shared<const Snapshot>(std::move(scan.next));
  auto listed = std::make_shared<std::vector<ModelLoadFailure>>();
  for (const auto& [key, failure] : scan.failures) listed->push_back(failure);
  failures_by_key_ = std::move(scan.failures);
  std::function<void(const Snapshot&)> on_swap;
  std::function<void(const ModelLoadFailure&)> on_load_failure;
  {
    std::lock_guard<std::mutex> lock(mu_);
    current_ = next;
    failures_ = std::move(listed);
    on_swap = on_swap_;
    on_load_failure = on_load_failure_;
  }
  if (on_load_failure) {
    for (const ModelLoadFailure& f : scan.new_failures) on_load_failure(f);
  }
  if (on_swap) on_swap(*next);
  return scan.report;
}

}  // namespace facetune::server
