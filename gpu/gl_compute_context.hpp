#pragma once
// A headless desktop OpenGL 4.3+ core context for compute, with double precision
// (GL_ARB_gpu_shader_fp64): EGL device enumeration first, Mesa's surfaceless platform as the
// fallback, eglBindAPI(EGL_OPENGL_API). No window system, no X11 libraries.
#include <cstdint>
#include <optional>
#include <string>

namespace shoal::gpu {

/// Environment variable that picks the EGL device (shared with the renderer): an index into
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
  std::int64_t max_ssbo_bytes = 0;     ///< GL_MAX_SHADER_STORAGE_BLOCK_SIZE
  int max_compute_ssbo_blocks = 0;     ///< GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS
  int max_group_count_x = 0;           ///< GL_MAX_COMPUTE_WORK_GROUP_COUNT[0]
  int max_group_count_y = 0;           ///< GL_MAX_COMPUTE_WORK_GROUP_COUNT[1]
  int ssbo_offset_alignment = 1;       ///< GL_SHADER_STORAGE_BUFFER_OFFSET_ALIGNMENT, bytes
};

/// An EGL display + desktop GL 4.3+ core context with no surface; owns both. Not copyable.
class GlComputeContext {
 public:
  /// Creates the context and makes it current on this thread. Throws GpuError, one line naming
  /// what is missing (GL 4.3 core, compute, fp64) and every EGL device that was tried.
  GlComputeContext();
  ~GlComputeContext();
  GlComputeContext(const GlComputeContext&) = delete;
  GlComputeContext& operator=(const GlComputeContext&) = delete;

  /// Makes this context current on the calling thread (cheap when it already is).
  void make_current();
  /// Waits until every command issued so far has completed (glFinish), e.g. to time a kernel.
  void finish();
  /// Which platform and device was chosen, e.g. "device 0 (EGL_MESA_device_software)".
  const std::string& device() const { return device_; }
  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& renderer() const { return renderer_; }
  /// GL_VERSION, e.g. "4.5 (Core Profile) Mesa 22.3.6".
  const std::string& version() const { return version_; }
  /// GL_VENDOR, e.g. "Mesa/X.org".
  const std::string& vendor() const { return vendor_; }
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
  std::string device_, renderer_, version_, vendor_;
  ComputeLimits limits_;
};

}  // namespace shoal::gpu
