#pragma once
// The one error type of gpu/: a missing context or extension, a shader that does not compile, a
// GL call that fails. what() is one line.
#include <stdexcept>
#include <string>

namespace shoal::gpu {

/// A GPU compute failure; what() is one line naming what is missing or which step failed.
class GpuError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace shoal::gpu
