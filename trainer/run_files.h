// The files a training run keeps in its output directory, written so that a
// run killed at any point (SIGKILL, OOM kill, power loss) can be resumed with
// `--resume` and leaves nothing half-written for a reader:
//
// - checkpoint.pt and model.ftb are written whole to a temporary sibling
//   (".<stem>.tmp-<pid>-<n><ext>", core/util/file.h), fsynced and renamed
//   into place; a checkpoint also carries a trailer (length, CRC-32, end
//   marker), so a truncated or damaged one is refused, never read.
// - train.csv is appended to row by row and fsynced before each checkpoint,
//   so a checkpoint never names a step whose row is not on disk; on resume
//   it is rewritten (atomically) to the rows of the checkpoint's steps, so
//   the log holds each step exactly once.
// - Temporaries left by a killed run are removed when a run starts.
//
// Test hook: FACETUNE_TRAIN_CRASH_AT=point:n[,point:n...] makes the process
// SIGKILL itself the n-th time (1-based, counted in this process) it reaches
// `point`: "step" (inside a step, between the discriminator's and the
// generator's update), "checkpoint" / "bundle" (halfway through writing the
// checkpoint's / bundle's temporary file), "log" (after a train.csv row,
// before that step's checkpoint). tests/trainer/trainer_crash_test.sh uses it
// to hit the write windows deterministically.
#ifndef FACETUNE_TRAINER_RUN_FILES_H_
#define FACETUNE_TRAINER_RUN_FILES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace facetune::trainer {

// The test hook above; does nothing unless FACETUNE_TRAIN_CRASH_AT names
// `point`.
void CrashPoint(absl::string_view point);

// Writes `bytes` to `path` atomically (temporary sibling, fsync, rename,
// fsync of the directory); CrashPoint(crash_point) halfway through the
// temporary file.
absl::Status WriteDurably(const std::string& path, absl::string_view bytes,
                          absl::string_view crash_point);

// Whether `name` (a file name, no directory) is one of core/util's
// temporary siblings: ".<stem>.tmp-<digits>-<digits>[.<ext>]".
bool IsTemporaryName(absl::string_view name);

// Removes the temporary siblings in `dir` (not recursive); returns their
// paths. A missing directory has none.
absl::StatusOr<std::vector<std::string>> RemoveStaleTemporaries(
    const std::string& dir);

// Takes an exclusive lock on `dir`/.train.lock for the life of the process
// (released by the kernel when it exits, killed or not), so that two runs
// never write, or clean up, one directory. FailedPrecondition when another
// process holds it.
absl::Status LockRunDirectory(const std::string& dir);

// A checkpoint's bytes: `archive` followed by a 20-byte trailer (archive
// length, CRC-32, end marker).
std::string FrameCheckpoint(absl::string_view archive);
// The archive of checkpoint bytes; DataLoss naming the fault for bytes
// without the end marker (truncated, or not a checkpoint), of the wrong
// length or with a checksum mismatch.
absl::StatusOr<absl::string_view> UnframeCheckpoint(absl::string_view bytes);
// The frame check of the checkpoint file at `path`, before the minutes of
// loading a dataset: OK when it is whole or absent, else the error that
// Trainer::LoadCheckpoint would give ("cannot load checkpoint PATH: ...").
absl::Status CheckCheckpointFile(const std::string& path);

// train.csv: the header, then one row per logged window, each line starting
// with its step.
class TrainLog {
 public:
  TrainLog() = default;
  TrainLog(const TrainLog&) = delete;
  TrainLog& operator=(const TrainLog&) = delete;
  ~TrainLog();

  // Opens `path` (nothing for an empty path): truncated and headed with
  // `header` when `fresh`, else appended to (headed if empty).
  absl::Status Open(const std::string& path, bool fresh,
                    absl::string_view header);
  // Appends one line (`row` ends with '\n'); a no-op when not open.
  absl::Status Append(absl::string_view row);
  // Flushes the rows to disk (fdatasync).
  absl::Status Sync();

 private:
  std::string path_;
  int fd_ = -1;
};

// Rewrites the log at `path`, atomically, to its header and its complete
// rows (ending in '\n') of steps 1..`step`, each step once and in order, so a
// run resumed at `step` appends exactly the rows that follow. Returns the
// number of lines dropped (rows written after the checkpoint, a row cut off
// by the kill). A missing file: 0, nothing written.
absl::StatusOr<int> TruncateTrainLog(const std::string& path, int64_t step);

}  // namespace facetune::trainer

#endif  // FACETUNE_TRAINER_RUN_FILES_H_
