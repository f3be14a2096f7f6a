#pragma once
// The one error type of render/: every failure (EGL, GL, ffmpeg, gnuplot, files) becomes one line.
#include <stdexcept>
#include <string>

namespace shoal::render {

/// A rendering, encoding or plotting failure; what() is one line naming the step that failed.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace shoal::render
