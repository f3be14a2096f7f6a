#pragma once
// A headless OpenGL ES 3.0 context: EGL device enumeration first, Mesa's surfaceless platform as
// the fallback. No window system, no DISPLAY, no X or Wayland libraries in our link line.
#include <string>

namespace shoal::render {

/// Environment variable that picks the EGL device: an index into eglQueryDevicesEXT's list, or
/// "surfaceless" for Mesa's surfaceless platform. Unset: the first device that initialises.
inline constexpr const char* kEglDeviceEnv = "SHOAL_EGL_DEVICE";

/// An EGL display + GLES 3.0 context with no surface; owns both. Not copyable, not movable.
class EglContext {
 public:
  /// Creates the context and makes it current on this thread. Throws RenderError naming the step
  /// and the EGL error name.
  EglContext();
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes this context current on the calling thread (cheap when it already is).
  void make_current();
  /// Which platform and device was chosen, e.g. "device 0 (EGL_MESA_device_software)".
  const std::string& description() const { return description_; }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& renderer() const { return renderer_; }

 private:
  void release();
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  void* surface_ = nullptr;  // EGLSurface: a 1x1 pbuffer only where surfaceless is unsupported
  std::string description_;
  std::string renderer_;
};

/// The symbolic name of an EGL error code, e.g. "EGL_BAD_DISPLAY".
const char* egl_error_name(int code);

}  // namespace shoal::render
