// Filesystem helpers that return absl::Status instead of throwing.
#ifndef FACETUNE_CORE_UTIL_FILE_H_
#define FACETUNE_CORE_UTIL_FILE_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace facetune {

// Reads a whole regular file. NotFound if it does not exist, InvalidArgument
// if it is not a regular file or is larger than `max_bytes`.
absl::StatusOr<std::string> ReadFileToString(const std::string& path,
                                             int64_t max_bytes = int64_t{1}
                                                                 << 32);

// Size in bytes of a regular file; NotFound / InvalidArgument as above.
absl::StatusOr<int64_t> RegularFileSize(const std::string& path);

// Writes `contents` to a temporary file beside `path`, flushes it to disk and
// renames it over `path`, so readers see either the old file or the new one,
// never a partial one. The temporary is removed on failure.
absl::Status WriteFileAtomically(const std::string& path,
                                 absl::string_view contents);

// A unique temporary path in the directory of `path` that keeps its extension
// ("dir/.name.tmp-<pid>-<n>.ext"), for writers that pick a format by extension.
std::string TemporarySiblingPath(const std::string& path);

// Renames `from` over `to` (same filesystem), as the last step of an atomic
// write; removes `from` on failure.
absl::Status CommitTemporary(const std::string& from, const std::string& to);

// Lower-cased extension without the dot ("obj" for "a/B.OBJ"); "" if none.
std::string LowerExtension(const std::string& path);

}  // namespace facetune

#endif  // FACETUNE_CORE_UTIL_FILE_H_
