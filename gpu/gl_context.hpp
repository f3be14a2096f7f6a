#pragma once
// The one headless OpenGL context of shoal, for computing and for drawing: a desktop GL 4.3+ core
// context made through EGL (eglBindAPI(EGL_OPENGL_API)), EGL device enumeration first, Mesa's
// surfaceless platform as the fallback. The compute backend asks it for double precision
// (GL_ARB_gpu_shader_fp64); the renderer (render/egl_context.hpp) draws with the same context, so
// it can read the backend's state buffers with no copy. No window system, no X11 libraries.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace shoal::gpu {

/// Environment variable that picks the EGL device (for computing and drawing alike): an index into
/// eglQueryDevicesEXT's list, or "surfaceless". Unset: the first device that gives a usable context.
inline constexpr const char* kEglDeviceEnv = "SHOAL_EGL_DEVICE";

/// Free and total device memory in KiB, from GL_NVX_gpu_memory_info or GL_ATI_meminfo.
struct MemoryInfo {
  std::int64_t free_kib = 0;   ///< currently available, KiB
  std::int64_t total_kib = 0;  ///< dedicated total, KiB (0 where the extension does not say)
  std::string source;          ///< the extension that answered
};

/// Limits of the context that the kernels size their dispatches and buffers by.
struct ComputeLimits {
  std::int64_t max_ssbo_bytes = 0;  ///< GL_MAX_SHADER_STORAGE_BLOCK_SIZE
  int max_compute_ssbo_blocks = 0;  ///< GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS
  int max_group_count_x = 0;        ///< GL_MAX_COMPUTE_WORK_GROUP_COUNT[0]
  int max_group_count_y = 0;        ///< GL_MAX_COMPUTE_WORK_GROUP_COUNT[1]
  int ssbo_offset_alignment = 1;    ///< GL_SHADER_STORAGE_BUFFER_OFFSET_ALIGNMENT, bytes
};

/// What a user of the context needs beyond a GL 4.3 core profile.
enum class ContextNeeds {
  kDraw,     ///< GL 4.3 core (the renderer's `#version 300 es` programs run through ARB_ES3_compatibility)
  kCompute,  ///< GL 4.3 core with GL_ARB_gpu_shader_fp64 (the compute kernels)
};

/// An EGL display + desktop GL 4.3+ core context (no surface where EGL_KHR_surfaceless_context is
/// present, else a 1x1 pbuffer); owns both. Not copyable, not movable.
class GlContext {
 public:
  /// Creates the context and makes it current on this thread. Throws GpuError, one line naming
  /// what is missing (GL 4.3 core, fp64 for kCompute) and every EGL device that was tried.
  explicit GlContext(ContextNeeds needs = ContextNeeds::kCompute);
  /// The same on the device `choice` names (as kEglDeviceEnv would: an index, "surfaceless", or
  /// "" for the first that works), whatever the environment says.
  GlContext(ContextNeeds needs, const std::string& choice);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  /// Makes this context current on the calling thread (cheap when it already is). Throws GpuError.
  void make_current();
  /// Waits until every command issued so far has completed (glFinish), e.g. to time a kernel.
  void finish();
  /// Which platform and device was chosen, e.g. "EGL device 0 (EGL_MESA_device_software)".
  const std::string& device() const { return device_; }
  /// EGL_VENDOR of the chosen display, e.g. "Mesa Project" or "NVIDIA".
  const std::string& egl_vendor() const { return egl_vendor_; }
  /// EGL_VERSION of the chosen display, e.g. "1.5".
  const std::string& egl_version() const { return egl_version_; }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& renderer() const { return renderer_; }
  /// GL_VERSION, e.g. "4.5 (Core Profile) Mesa 22.3.6".
  const std::string& version() const { return version_; }
  /// GL_MAJOR_VERSION * 10 + GL_MINOR_VERSION, e.g. 45 (the version by its numbers: drivers word
  /// GL_VERSION differently, NVIDIA's "4.6.0 NVIDIA 550.54" names no profile).
  int version_number() const { return version_number_; }
  /// True when GL_CONTEXT_PROFILE_MASK has the core bit.
  bool core_profile() const { return core_profile_; }
  /// GL_VENDOR, e.g. "Mesa".
  const std::string& vendor() const { return vendor_; }
  /// True when the context has GL_ARB_gpu_shader_fp64 (always, for a kCompute context).
  bool has_fp64() const { return fp64_; }
  /// True for Mesa's CPU rasterisers (llvmpipe, softpipe): buffers live in system memory.
  bool is_software() const;
  /// The compute limits of this context.
  const ComputeLimits& limits() const { return limits_; }
  /// Free device memory where GL_NVX_gpu_memory_info or GL_ATI_meminfo is present; else nullopt.
  std::optional<MemoryInfo> memory_info() const;
  /// True when the context lists the GL extension `name`.
  bool has_extension(const std::string& name) const;

 private:
  void release();
  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  void* surface_ = nullptr;  // EGLSurface: a 1x1 pbuffer only where surfaceless is unsupported
  std::string device_, egl_vendor_, egl_version_, renderer_, version_, vendor_;
  bool fp64_ = false;
  int version_number_ = 0;
  bool core_profile_ = false;
  ComputeLimits limits_;
};

/// The process's one context, shared by everyone who asks while it lives (the GPU backend and the
/// renderer of the same run draw and compute in it): made on the first call, destroyed with the
/// last holder. A kCompute request on a live context without fp64 throws GpuError.
std::shared_ptr<GlContext> shared_context(ContextNeeds needs);

/// What EGL offers before any display is opened: the devices eglQueryDevicesEXT lists (each
/// named by its strongest extension, e.g. "EGL_NV_device_cuda"), whether the surfaceless
/// platform is there, and the client extensions.
struct EglPlatforms {
  std::vector<std::string> devices;
  bool can_enumerate = false;  ///< EGL_EXT_device_enumeration or _base, with EGL_EXT_platform_device
  bool surfaceless = false;    ///< EGL_MESA_platform_surfaceless
  std::string client_extensions;
};
EglPlatforms egl_platforms();

/// The symbolic name of an EGL error code, e.g. "EGL_BAD_DISPLAY".
const char* egl_error_name(int code);

}  // namespace shoal::gpu
