#include "render/readback.hpp"

#include <GLES3/gl3.h>

#include "render/gl_util.hpp"
#include "render/render_error.hpp"

namespace shoal::render {

Readback::Readback(int width, int height, int depth)
    : width_(width),
      height_(height),
      depth_(depth < 1 ? 1 : depth),
      pbos_(static_cast<std::size_t>(depth_)),
      fences_(static_cast<std::size_t>(depth_), nullptr) {
  glGenBuffers(depth_, pbos_.data());
  const auto bytes = static_cast<GLsizeiptr>(width_) * height_ * 4;
  for (unsigned pbo : pbos_) {
    glBindBuffer(GL_PIXEL_PACK_BUFFER, pbo);
    glBufferData(GL_PIXEL_PACK_BUFFER, bytes, nullptr, GL_STREAM_READ);
  }
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  check_gl("creating the readback buffers");
}

Readback::~Readback() {
  for (void* f : fences_)
    if (f != nullptr) glDeleteSync(static_cast<GLsync>(f));
  glDeleteBuffers(depth_, pbos_.data());
}

void Readback::push(unsigned fbo, const Sink& sink) {
  if (count_ == depth_) pop(sink);
  const int slot = (head_ + count_) % depth_;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, pbos_[static_cast<std::size_t>(slot)]);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width_, height_, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);  // into the PBO
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  fences_[static_cast<std::size_t>(slot)] = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  // Submit now, so the copy runs while the caller draws the next frame.
  glFlush();
  check_gl("glReadPixels into a pixel buffer");
  ++count_;
}

void Readback::flush(const Sink& sink) {
  while (count_ > 0) pop(sink);
}

void Readback::pop(const Sink& sink) {
  const auto slot = static_cast<std::size_t>(head_);
  auto fence = static_cast<GLsync>(fences_[slot]);
  if (fence != nullptr) {
    // Wait without a deadline (GL_TIMEOUT_IGNORED is not allowed here): loop on 1 s waits.
    GLenum r;
    while ((r = glClientWaitSync(fence, GL_SYNC_FLUSH_COMMANDS_BIT, 1000000000ull)) == GL_TIMEOUT_EXPIRED) {
    }
    glDeleteSync(fence);
    fences_[slot] = nullptr;
    if (r == GL_WAIT_FAILED) check_gl("glClientWaitSync");
  }
  const auto bytes = static_cast<GLsizeiptr>(width_) * height_ * 4;
  glBindBuffer(GL_PIXEL_PACK_BUFFER, pbos_[slot]);
  const void* p = glMapBufferRange(GL_PIXEL_PACK_BUFFER, 0, bytes, GL_MAP_READ_BIT);
  if (p == nullptr) {
    check_gl("glMapBufferRange(readback)");
    throw RenderError("GL: glMapBufferRange(readback) returned null");
  }
  head_ = (head_ + 1) % depth_;
  --count_;
  // Unmap even if the sink throws (a dead ffmpeg), so the buffer stays usable for teardown.
  struct Unmap {
    ~Unmap() {
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
      glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    }
  } unmap;
  sink(std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(p), static_cast<std::size_t>(bytes)));
}

}  // namespace shoal::render
