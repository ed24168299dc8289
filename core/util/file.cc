#include "core/util/file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"

namespace facetune {
namespace fs = std::filesystem;

absl::StatusOr<int64_t> RegularFileSize(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    return absl::NotFoundError(absl::StrCat("no such file: ", path));
  }
  if (!fs::is_regular_file(st)) {
    return absl::InvalidArgumentError(
        absl::StrCat("not a regular file: ", path));
  }
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) {
    return absl::UnavailableError(
        absl::StrCat("cannot stat ", path, ": ", ec.message()));
  }
  return static_cast<int64_t>(size);
}

absl::StatusOr<std::string> ReadFileToString(const std::string& path,
                                             int64_t max_bytes) {
  absl::StatusOr<int64_t> size = RegularFileSize(path);
  if (!size.ok()) return size.status();
  if (*size > max_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        path, " is ", *size, " bytes, more than the limit of ", max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot open ", path, ": ", std::strerror(errno)));
  }
  std::string data(static_cast<size_t>(*size), '\0');
  in.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (in.gcount() != static_cast<std::streamsize>(data.size())) {
    return absl::DataLossError(absl::StrCat("short read from ", path));
  }
  return data;
}

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  return absl::AsciiStrToLower(ext);
}

std::string TemporarySiblingPath(const std::string& path) {
  static std::atomic<uint64_t> counter{0};
  const fs::path p(path);
  const std::string name =
      absl::StrCat(".", p.stem().string(), ".tmp-", ::getpid(), "-",
                   counter.fetch_add(1), p.extension().string());
  return (p.parent_path() / name).string();
}

absl::Status CommitTemporary(const std::string& from, const std::string& to) {
  // fsync the data before the rename so a crash cannot leave an empty file.
  const int fd = ::open(from.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) {
    fs::remove(from, ec);
    return absl::UnavailableError(
        absl::StrCat("cannot rename ", from, " to ", to, ": ", ec.message()));
  }
  return absl::OkStatus();
}

absl::Status WriteFileAtomically(const std::string& path,
                                 absl::string_view contents) {
  const std::string tmp = TemporarySiblingPath(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot create ", tmp, ": ", std::strerror(errno)));
    }
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      return absl::ResourceExhaustedError(
          absl::StrCat("cannot write ", tmp, " (disk full?)"));
    }
  }
  return CommitTemporary(tmp, path);
}

}  // namespace facetune
