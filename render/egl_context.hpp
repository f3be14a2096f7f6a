#pragma once
// The renderer's hold on shoal's one headless OpenGL context (gpu/gl_context.hpp): a desktop GL
// 4.3 core context made through EGL, device enumeration first, Mesa's surfaceless platform as the
// fallback. While a GPU backend runs, the renderer draws in the very context it computes in.
// No window system, no DISPLAY, no X or Wayland libraries in our link line.
#include <memory>
#include <string>

#include "gpu/gl_context.hpp"

namespace shoal::render {

/// Environment variable that picks the EGL device: an index into eglQueryDevicesEXT's list, or
/// "surfaceless" for Mesa's surfaceless platform. Unset: the first device that initialises.
inline constexpr const char* kEglDeviceEnv = gpu::kEglDeviceEnv;

/// A share of the process's GL context (gpu::shared_context) for drawing. Not copyable.
class EglContext {
 public:
  /// Takes the shared context (creating it when nobody holds one) and makes it current on this
  /// thread. Throws RenderError, one line naming the step and every EGL device tried.
  EglContext();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes this context current on the calling thread (cheap when it already is).
  void make_current();
  /// Which platform and device was chosen, e.g. "EGL device 0 (EGL_MESA_device_software)".
  const std::string& description() const { return gl_->device(); }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& renderer() const { return gl_->renderer(); }
  /// The shared context itself (GL_VERSION, vendor, limits).
  gpu::GlContext& gl() { return *gl_; }

 private:
  std::shared_ptr<gpu::GlContext> gl_;
};

/// The symbolic name of an EGL error code, e.g. "EGL_BAD_DISPLAY".
inline const char* egl_error_name(int code) { return gpu::egl_error_name(code); }

}  // namespace shoal::render
