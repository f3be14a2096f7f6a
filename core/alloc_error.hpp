#pragma once
// An allocation that failed, with its size: a bare std::bad_alloc under `ulimit -v` said nothing
// about what could not be allocated. Building the message allocates nothing (it may be thrown
// when memory is exhausted).
#include <cstddef>
#include <cstdio>
#include <new>

namespace shoal::sim {

/// std::bad_alloc that says how many bytes, and for what, could not be allocated.
class AllocationError : public std::bad_alloc {
 public:
  /// `what` is a static description ("a fleet-state column") or nullptr.
  AllocationError(std::size_t bytes, const char* what) noexcept : bytes_(bytes) {
    const double mib = static_cast<double>(bytes) / 1048576.0;
    if (what != nullptr)
      std::snprintf(msg_, sizeof msg_, "could not allocate %.1f MiB (%zu bytes) for %s", mib, bytes, what);
    else
      std::snprintf(msg_, sizeof msg_, "could not allocate %.1f MiB (%zu bytes)", mib, bytes);
  }
  const char* what() const noexcept override { return msg_; }
  /// Bytes asked for.
  std::size_t bytes() const noexcept { return bytes_; }

 private:
  std::size_t bytes_;
  char msg_[160];
};

}  // namespace shoal::sim
