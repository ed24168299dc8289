#include "trainer/run_files.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/util/crc32.h"
#include "core/util/file.h"
#include "core/util/status_macros.h"

namespace facetune::trainer {
namespace {
namespace fs = std::filesystem;

constexpr char kCheckpointMarker[] = "FTCKPT1\n";  // 8 bytes
constexpr size_t kTrailerBytes = 8 + 4 + 8;        // length, CRC, marker

absl::Status Errno(absl::string_view what, const std::string& path) {
  return absl::UnavailableError(
      absl::StrCat("cannot ", what, " ", path, ": ", std::strerror(errno)));
}

// Writes all of `bytes` to `fd`.
absl::Status WriteAll(int fd, absl::string_view bytes,
                      const std::string& path) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Errno("write", path);
    bytes.remove_prefix(static_cast<size_t>(n));
  }
  return absl::OkStatus();
}

// fsync of a directory, so that a rename in it survives a power loss.
void SyncDirectory(const std::string& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void PutLe(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>(v >> 8 * i));
}

uint64_t GetLe(const char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v |= static_cast<uint64_t>(static_cast<unsigned char>(p[i])) << 8 * i;
  return v;
}

// FACETUNE_TRAIN_CRASH_AT, parsed once: point -> the arrival that kills.
class CrashPlan {
 public:
  static CrashPlan& Get() {
    static CrashPlan* plan = new CrashPlan(std::getenv(kEnv));
    return *plan;
  }
  void Reach(absl::string_view point) {
    if (at_.empty()) return;
    std::lock_guard<std::mutex> lock(mu_);
    const auto it = at_.find(std::string(point));
    if (it == at_.end()) return;
    if (++reached_[it->first] == it->second) ::raise(SIGKILL);
  }

 private:
  static constexpr char kEnv[] = "FACETUNE_TRAIN_CRASH_AT";
  explicit CrashPlan(const char* spec) {
    if (spec == nullptr) return;
    for (absl::string_view item : absl::StrSplit(spec, ',')) {
      const std::pair<absl::string_view, absl::string_view> kv =
          absl::StrSplit(item, absl::MaxSplits(':', 1));
      int64_t n = 0;
      if (!absl::SimpleAtoi(kv.second, &n) || n < 1) n = 1;
      at_[std::string(absl::StripAsciiWhitespace(kv.first))] = n;
    }
  }
  std::mutex mu_;
  std::map<std::string, int64_t> at_, reached_;
};

}  // namespace

void CrashPoint(absl::string_view point) { CrashPlan::Get().Reach(point); }

absl::Status WriteDurably(const std::string& path, absl::string_view bytes,
                          absl::string_view crash_point) {
  const std::string tmp = TemporarySiblingPath(path);
  const int fd =
      ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Errno("create", tmp);
  const size_t half = bytes.size() / 2;
  absl::Status s = WriteAll(fd, bytes.substr(0, half), tmp);
  if (s.ok() && !crash_point.empty()) CrashPoint(crash_point);
  if (s.ok()) s = WriteAll(fd, bytes.substr(half), tmp);
  if (s.ok() && ::fsync(fd) != 0) s = Errno("fsync", tmp);
  if (::close(fd) != 0 && s.ok()) s = Errno("close", tmp);
  if (s.ok() && ::rename(tmp.c_str(), path.c_str()) != 0) {
    s = Errno(absl::StrCat("rename ", tmp, " to"), path);
  }
  if (!s.ok()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return s;
  }
  SyncDirectory(fs::path(path).parent_path().string());
  return absl::OkStatus();
}

bool IsTemporaryName(absl::string_view name) {
  if (name.size() < 2 || name[0] != '.') return false;
  auto digits = [](absl::string_view* s) {
    size_t n = 0;
    while (n < s->size() && absl::ascii_isdigit((*s)[n])) ++n;
    s->remove_prefix(n);
    return n > 0;
  };
  constexpr absl::string_view kTag = ".tmp-";
  for (size_t at = name.find(kTag, 1); at != absl::string_view::npos;
       at = name.find(kTag, at + 1)) {
    absl::string_view rest = name.substr(at + kTag.size());
    if (!digits(&rest) || rest.empty() || rest[0] != '-') continue;
    rest.remove_prefix(1);
    if (!digits(&rest)) continue;
    // Nothing, or one extension (".ext", no further dot).
    if (rest.empty() || (rest[0] == '.' && rest.size() > 1 &&
                         rest.find('.', 1) == absl::string_view::npos)) {
      return true;
    }
  }
  return false;
}

absl::StatusOr<std::vector<std::string>> RemoveStaleTemporaries(
    const std::string& dir) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return removed;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec) ||
        !IsTemporaryName(e.path().filename().string())) {
      continue;
    }
    if (!fs::remove(e.path(), ec) || ec) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot remove stale temporary ", e.path().string(),
                       ": ", ec.message()));
    }
    removed.push_back(e.path().string());
  }
  if (ec) {
    return absl::UnavailableError(
        absl::StrCat("cannot list ", dir, ": ", ec.message()));
  }
  return removed;
}

absl::Status LockRunDirectory(const std::string& dir) {
  const std::string path = dir + "/.train.lock";
  // Kept open for the life of the process: the lock goes with it.
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Errno("create", path);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == EWOULDBLOCK) {
      return absl::FailedPreconditionError(
          absl::StrCat("another facetune-train is writing ", dir, " (", path,
                       " is locked)"));
    }
    errno = err;
    return Errno("lock", path);
  }
  return absl::OkStatus();
}

std::string FrameCheckpoint(absl::string_view archive) {
  std::string out(archive);
  PutLe(archive.size(), 8, &out);
  PutLe(Crc32(archive.data(), archive.size()), 4, &out);
  out.append(kCheckpointMarker, 8);
  return out;
}

absl::StatusOr<absl::string_view> UnframeCheckpoint(absl::string_view bytes) {
  if (bytes.size() < kTrailerBytes ||
      bytes.substr(bytes.size() - 8) != absl::string_view(kCheckpointMarker)) {
    return absl::DataLossError(
        absl::StrCat("no checkpoint end marker in its ", bytes.size(),
                     " bytes: truncated, or not a facetune-train checkpoint"));
  }
  const size_t body = bytes.size() - kTrailerBytes;
  const uint64_t length = GetLe(bytes.data() + body, 8);
  if (length != body) {
    return absl::DataLossError(
        absl::StrCat("checkpoint length mismatch: the "
                     "trailer says ",
                     length, " bytes, the file holds ", body));
  }
  const uint32_t stored =
      static_cast<uint32_t>(GetLe(bytes.data() + body + 8, 4));
  const uint32_t actual = Crc32(bytes.data(), body);
  if (stored != actual) {
    return absl::DataLossError(
        absl::StrCat("corrupt checkpoint: checksum mismatch (stored CRC-32 ",
                     stored, ", computed ", actual, ")"));
  }
  return bytes.substr(0, body);
}

absl::Status CheckCheckpointFile(const std::string& path) {
  const absl::StatusOr<std::string> bytes = ReadFileToString(path);
  if (absl::IsNotFound(bytes.status())) return absl::OkStatus();
  RETURN_IF_ERROR(bytes.status());
  const absl::Status s = UnframeCheckpoint(*bytes).status();
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat("cannot load checkpoint ", path,
                                             ": ", s.message()));
}

TrainLog::~TrainLog() {
  if (fd_ >= 0) ::close(fd_);
}

absl::Status TrainLog::Open(const std::string& path, bool fresh,
                            absl::string_view header) {
  if (path.empty()) return absl::OkStatus();
  path_ = path;
  fd_ = ::open(
      path.c_str(),
      O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (fresh ? O_TRUNC : 0), 0644);
  if (fd_ < 0) return Errno("open", path);
  const off_t size = ::lseek(fd_, 0, SEEK_END);
  if (size == 0) return Append(header);
  return absl::OkStatus();
}

absl::Status TrainLog::Append(absl::string_view row) {
  if (fd_ < 0) return absl::OkStatus();
  return WriteAll(fd_, row, path_);
}

absl::Status TrainLog::Sync() {
  if (fd_ < 0 || ::fdatasync(fd_) == 0) return absl::OkStatus();
  return Errno("fdatasync", path_);
}

absl::StatusOr<int> TruncateTrainLog(const std::string& path, int64_t step) {
  absl::StatusOr<std::string> text = ReadFileToString(path);
  if (absl::IsNotFound(text.status())) return 0;
  RETURN_IF_ERROR(text.status());
  std::string kept;
  int dropped = 0;
  int64_t last = 0;
  size_t begin = 0;
  bool header = true;
  while (begin < text->size()) {
    const size_t end = text->find('\n', begin);
    const bool complete = end != std::string::npos;
    const absl::string_view line = absl::string_view(*text).substr(
        begin, complete ? end + 1 - begin : std::string::npos);
    begin = complete ? end + 1 : text->size();
    int64_t s = 0;
    const bool is_row = absl::SimpleAtoi(
        line.substr(0, std::min(line.find(','), line.size())), &s);
    if (header && !is_row && complete) {  // the header line
      absl::StrAppend(&kept, line);
    } else if (complete && is_row && s > last && s <= step) {
      absl::StrAppend(&kept, line);
      last = s;
    } else {
      ++dropped;
    }
    header = false;
  }
  if (dropped > 0) RETURN_IF_ERROR(WriteDurably(path, kept, ""));
  return dropped;
}

}  // namespace facetune::trainer
