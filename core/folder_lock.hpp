#pragma once
// An exclusive lock on a run's output folder: `shoal run` and `shoal resume` hold it for their
// whole life, so that a second process writing the same folder is refused with one line instead of
// silently replacing the first's outputs. flock(2) on DIR/.shoal.lock: the kernel releases it when
// the process ends, however it ends (a SIGKILL leaves the file, never a held lock); a process that
// created the file removes it when it lets go. docs/robustness.md.
#include <filesystem>
#include <stdexcept>
#include <string>

namespace shoal::sim {

/// Another process holds the folder's lock; what() is one line naming the folder.
class FolderBusyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Name of the lock file inside an output folder.
inline constexpr const char* kLockName = ".shoal.lock";

/// Holds the lock on one output folder until destroyed.
class FolderLock {
 public:
  /// Takes the lock on `dir` (which must exist), without waiting. Throws FolderBusyError when
  /// another process holds it, std::runtime_error (with the errno's text) when the lock file
  /// cannot be opened. The lock file is opened with O_NOFOLLOW: a planted link is refused.
  explicit FolderLock(const std::filesystem::path& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
  bool created_ = false;  // this process created the lock file (and removes it again)
  std::filesystem::path file_;
};

}  // namespace shoal::sim
