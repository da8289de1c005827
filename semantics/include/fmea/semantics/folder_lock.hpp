// One run per output folder: an advisory lock (flock(2)) on FOLDER/.lock, held for as long as a
// FolderLock lives (for a command, the life of its process).
//
//   const FolderLock lock(out, "fmeanet reproduce");   // throws FolderInUseError if taken
//   ... write into out ...
//
// The kernel drops a flock when the process that holds it ends, however it ends: a run killed
// with SIGKILL or by a crash leaves no stale lock, so resuming it needs no clean-up. The lock file
// records who holds it (one line of JSON: pid, host, UTC start time, what the run is), only so that
// a refused run can say who it is waiting for; the flock alone decides (docs/formats.md, "Folder
// lock"). A lock ended normally removes its file; one ended by a kill leaves it with the old
// record, which the next run overwrites.
//
// A run split over several processes that share one folder (the ranks of a sharded
// `fmeanet reproduce`) takes it with a `share` name per process: each holds FOLDER/.lock shared
// and FOLDER/.lock.<share> exclusively, so the shares run side by side while a whole-folder run,
// or a second process of the same share, is refused.
//
// Advisory: only code that takes the lock is kept out. It works between processes of one host
// and, on Linux, over NFS (flock is emulated with fcntl locks there).
#pragma once

#include <stdexcept>
#include <string>

namespace fmea::semantics {

// The lock file's name inside the locked folder.
inline constexpr char kFolderLockFile[] = ".lock";

// The folder is in use: what() names the folder, the holder as its lock file records it and the
// lock file, e.g. "runs/a is in use by another run (fmeanet train, pid 1234 on host x since
// 2026-12-22T02:10:00Z; lock file runs/a/.lock); one run per folder: wait for that run to end,
// or choose another output folder".
class FolderInUseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class FolderLock {
 public:
  // Creates `folder` (and its parents) if missing, then takes its lock without waiting.
  // `holder` says what this run is ("fmeanet train (fmea-net, seed 3)"), for the message of a run
  // refused while this one holds the lock. `share` (letters, digits, '-', '_'; empty: the whole
  // folder) names this process's share of a split run, as above.
  // Throws FolderInUseError when another holder has it (another process, or another FolderLock
  // of this process), and std::runtime_error naming the path and the reason for anything else
  // (the folder cannot be created, the lock file cannot be opened or is not a regular file).
  FolderLock(const std::string& folder, const std::string& holder, const std::string& share = "");
  // Releases the lock (and removes the lock files no other process holds).
  ~FolderLock();
  FolderLock(FolderLock&& other) noexcept;
  FolderLock& operator=(FolderLock&& other) noexcept;
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  // FOLDER/.lock.
  const std::string& lock_file() const { return whole_path_; }

 private:
  void release() noexcept;

  std::string whole_path_;  // FOLDER/.lock
  std::string share_path_;  // FOLDER/.lock.<share>, or empty
  int whole_fd_ = -1;       // LOCK_EX (whole folder) or LOCK_SH (a share)
  int share_fd_ = -1;       // LOCK_EX on the share's file
};

}  // namespace fmea::semantics
