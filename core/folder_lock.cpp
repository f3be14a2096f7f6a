#include "core/folder_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace shoal::sim {

FolderLock::FolderLock(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / kLockName;
  file_ = file;
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY, 0644);
  created_ = fd_ >= 0;
  if (fd_ < 0 && errno == EEXIST) fd_ = ::open(file.c_str(), O_RDWR | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY);
  if (fd_ < 0) {
    const int e = errno;  // taken at once: the message below must carry this errno, not a later one
    throw std::runtime_error(file.string() + ": cannot open the folder's lock file: " + std::strerror(e));
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    if (created_) ::unlink(file.c_str());  // we made it a moment ago: the folder stays as found
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw FolderBusyError(dir.string() +
                            ": another shoal is writing this folder; wait for it to end or use "
                            "another --out");
    throw std::runtime_error(file.string() + ": cannot lock the folder: " + std::strerror(e));
  }
}

FolderLock::~FolderLock() {
  if (fd_ < 0) return;
  // The lock file goes with the lock when this process made it (a run leaves no file its run.json
  // does not list, a refused resume leaves the folder as found). Removed while still locked: a
  // process that opened it before is refused, one that comes after makes a new one.
  if (created_) ::unlink(file_.c_str());
  ::close(fd_);  // releases the flock
}

}  // namespace shoal::sim
