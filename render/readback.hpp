#pragma once
// Asynchronous readback through a ring of pixel buffer objects: glReadPixels into a PBO returns
// at once, and the frame is mapped a few frames later, so drawing frame k+depth overlaps the copy
// of frame k (on a GPU; on llvmpipe the copy happens at map time, with the same result).
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace shoal::render {

/// A ring of `depth` PBOs for width x height RGBA8 frames. Needs its context current in every call.
class Readback {
 public:
  /// Receives one frame: width*height*4 bytes, top row first; valid only during the call.
  using Sink = std::function<void(std::span<const std::uint8_t>)>;

  /// Creates the ring; throws RenderError.
  Readback(int width, int height, int depth = 3);
  ~Readback();
  Readback(const Readback&) = delete;
  Readback& operator=(const Readback&) = delete;

  /// Starts reading framebuffer `fbo`; when the ring is full, first hands the oldest frame to `sink`.
  void push(unsigned fbo, const Sink& sink);
  /// Hands every pending frame to `sink`, oldest first.
  void flush(const Sink& sink);
  /// Frames started but not yet handed on.
  int pending() const { return count_; }

 private:
  void pop(const Sink& sink);
  int width_, height_, depth_;
  std::vector<unsigned> pbos_;
  std::vector<void*> fences_;  // GLsync per slot
  int head_ = 0, count_ = 0;   // head_: the oldest pending slot
};

}  // namespace shoal::render
