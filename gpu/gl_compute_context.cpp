#include "gpu/gl_compute_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <string_view>
#include <vector>

#include "gpu/gl.hpp"
#include "gpu/gpu_error.hpp"

namespace shoal::gpu {

namespace {

const char* egl_error_name(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT: return "EGL_BAD_DEVICE_EXT";
    default: return "unknown EGL error";
  }
}

// EGL displays are per-device singletons shared with the renderer's context: count our users and
// terminate only with the last one (eglTerminate would destroy another user's context).
std::mutex g_mutex;
std::map<EGLDisplay, int> g_users;

bool listed(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  const std::string_view all(list);
  for (std::size_t pos = 0; (pos = all.find(name, pos)) != std::string_view::npos; pos += name.size()) {
    const std::size_t end = pos + name.size();
    if ((pos == 0 || all[pos - 1] == ' ') && (end == all.size() || all[end] == ' ')) return true;
  }
  return false;
}

template <class F>
F load(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

struct Candidate {
  EGLDisplay display;
  std::string description;
};

void unref(EGLDisplay dpy) {
  std::lock_guard lock(g_mutex);
  if (--g_users[dpy] == 0) {
    g_users.erase(dpy);
    eglTerminate(dpy);
  }
}

// Tries one display: a GL 4.3 core context, current, with compute and fp64. On failure returns
// the reason (and leaves nothing behind) so the caller can try the next device.
EGLContext try_display(EGLDisplay dpy, std::string& why) {
  auto egl_failed = [&](const std::string& step) {
    why = step + " failed (" + egl_error_name(eglGetError()) + ")";
    return EGL_NO_CONTEXT;
  };
  if (eglInitialize(dpy, nullptr, nullptr) != EGL_TRUE) return egl_failed("eglInitialize");
  {
    std::lock_guard lock(g_mutex);
    ++g_users[dpy];
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    egl_failed("eglBindAPI(EGL_OPENGL_API)");
    unref(dpy);
    return EGL_NO_CONTEXT;
  }
  const char* exts = eglQueryString(dpy, EGL_EXTENSIONS);
  if (!listed(exts, "EGL_KHR_surfaceless_context") || !listed(exts, "EGL_KHR_no_config_context")) {
    why = "no EGL_KHR_surfaceless_context / EGL_KHR_no_config_context";
    unref(dpy);
    return EGL_NO_CONTEXT;
  }
  const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 3,
                            EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext ctx = eglCreateContext(dpy, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
  if (ctx == EGL_NO_CONTEXT) {
    egl_failed("eglCreateContext(OpenGL 4.3 core)");
    unref(dpy);
    return EGL_NO_CONTEXT;
  }
  if (eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx) != EGL_TRUE) {
    egl_failed("eglMakeCurrent");
    eglDestroyContext(dpy, ctx);
    unref(dpy);
    return EGL_NO_CONTEXT;
  }
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  bool fp64 = false;
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (e != nullptr && std::string_view(e) == "GL_ARB_gpu_shader_fp64") fp64 = true;
  }
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const std::string v = version != nullptr ? version : "(null)";
  if (major * 10 + minor < 43 || !fp64) {
    why = major * 10 + minor < 43 ? "GL_VERSION " + v + " is below 4.3 (no compute shaders)"
                                  : "GL_VERSION " + v + " lacks GL_ARB_gpu_shader_fp64";
    eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(dpy, ctx);
    unref(dpy);
    return EGL_NO_CONTEXT;
  }
  return ctx;
}

std::string device_name(EGLDeviceEXT dev, PFNEGLQUERYDEVICESTRINGEXTPROC query_string) {
  if (query_string == nullptr) return "?";
  const char* exts = query_string(dev, EGL_EXTENSIONS);
  if (listed(exts, "EGL_MESA_device_software")) return "EGL_MESA_device_software";
  if (listed(exts, "EGL_NV_device_cuda")) return "EGL_NV_device_cuda";
  if (listed(exts, "EGL_EXT_device_drm")) return "EGL_EXT_device_drm";
  return exts != nullptr ? std::string(exts).substr(0, 40) : "?";
}

std::string gl_string(GLenum name) {
  const auto* s = reinterpret_cast<const char*>(glGetString(name));
  return s != nullptr ? s : "?";
}

}  // namespace

GlComputeContext::GlComputeContext() {
  const std::string prefix = "gpu: no usable OpenGL 4.3 core context with fp64";
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client == nullptr) throw GpuError(prefix + ": EGL has no client extensions (no EGL 1.5 / EGL_EXT_client_extensions)");
  auto get_platform_display = load<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (get_platform_display == nullptr || !listed(client, "EGL_EXT_platform_base"))
    throw GpuError(prefix + ": eglGetPlatformDisplayEXT unavailable (no EGL_EXT_platform_base)");

  const char* env = std::getenv(kEglDeviceEnv);
  const std::string choice = env != nullptr ? env : "";
  const bool want_surfaceless = choice == "surfaceless";
  long want = -1;
  if (!choice.empty() && !want_surfaceless) {
    char* end = nullptr;
    want = std::strtol(choice.c_str(), &end, 10);
    if (end == choice.c_str() || *end != '\0' || want < 0)
      throw GpuError(std::string("gpu: ") + kEglDeviceEnv + "='" + choice + "' is neither a device index nor 'surfaceless'");
  }
  std::vector<Candidate> candidates;
  const bool can_enumerate = listed(client, "EGL_EXT_device_enumeration") && listed(client, "EGL_EXT_platform_device");
  if (!want_surfaceless && can_enumerate) {
    auto query_devices = load<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    auto query_string = load<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
    EGLint count = 0;
    if (query_devices == nullptr || query_devices(0, nullptr, &count) != EGL_TRUE)
      throw GpuError(prefix + ": eglQueryDevicesEXT failed (" + egl_error_name(eglGetError()) + ")");
    std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
    if (count > 0 && query_devices(count, devices.data(), &count) != EGL_TRUE)
      throw GpuError(prefix + ": eglQueryDevicesEXT failed (" + egl_error_name(eglGetError()) + ")");
    if (want >= count)
      throw GpuError(std::string("gpu: ") + kEglDeviceEnv + "=" + choice + " but only " + std::to_string(count) +
                     " EGL device(s) found");
    for (EGLint i = 0; i < count; ++i) {
      if (want >= 0 && i != want) continue;
      const auto dev = devices[static_cast<std::size_t>(i)];
      const std::string name = "EGL device " + std::to_string(i) + " (" + device_name(dev, query_string) + ")";
      EGLDisplay dpy = get_platform_display(EGL_PLATFORM_DEVICE_EXT, dev, nullptr);
      candidates.push_back({dpy, name});
    }
  } else if (want >= 0) {
    throw GpuError(std::string("gpu: ") + kEglDeviceEnv + "=" + choice +
                   " but EGL_EXT_device_enumeration / EGL_EXT_platform_device are unavailable");
  }
  if (want < 0 && listed(client, "EGL_MESA_platform_surfaceless"))
    candidates.push_back({get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr),
                          "Mesa surfaceless platform"});
  if (candidates.empty())
    throw GpuError(prefix + (want_surfaceless ? ": surfaceless requested but EGL_MESA_platform_surfaceless unavailable"
                                              : ": no EGL device and no Mesa surfaceless platform"));
  std::string tried;
  for (const Candidate& c : candidates) {
    std::string why;
    EGLContext ctx = c.display == EGL_NO_DISPLAY ? EGL_NO_CONTEXT : try_display(c.display, why);
    if (c.display == EGL_NO_DISPLAY) why = "eglGetPlatformDisplayEXT failed";
    if (ctx != EGL_NO_CONTEXT) {
      display_ = c.display;
      context_ = ctx;
      device_ = c.description;
      break;
    }
    tried += (tried.empty() ? "" : "; ") + c.description + ": " + why;
  }
  if (context_ == nullptr) throw GpuError(prefix + ": " + tried);
  renderer_ = gl_string(GL_RENDERER);
  version_ = gl_string(GL_VERSION);
  vendor_ = gl_string(GL_VENDOR);
  GLint64 bytes = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &bytes);
  limits_.max_ssbo_bytes = bytes;
  glGetIntegerv(GL_MAX_COMPUTE_SHADER_STORAGE_BLOCKS, &limits_.max_compute_ssbo_blocks);
  glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 0, &limits_.max_group_count_x);
  glGetIntegeri_v(GL_MAX_COMPUTE_WORK_GROUP_COUNT, 1, &limits_.max_group_count_y);
  glGetIntegerv(GL_SHADER_STORAGE_BUFFER_OFFSET_ALIGNMENT, &limits_.ssbo_offset_alignment);
}

GlComputeContext::~GlComputeContext() { release(); }

void GlComputeContext::release() {
  if (context_ == nullptr) return;
  auto* dpy = static_cast<EGLDisplay>(display_);
  if (eglGetCurrentContext() == context_) eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  eglDestroyContext(dpy, static_cast<EGLContext>(context_));
  context_ = nullptr;
  unref(dpy);
}

void GlComputeContext::make_current() {
  if (eglGetCurrentContext() == context_) return;
  if (eglMakeCurrent(static_cast<EGLDisplay>(display_), EGL_NO_SURFACE, EGL_NO_SURFACE,
                     static_cast<EGLContext>(context_)) != EGL_TRUE)
    throw GpuError(std::string("gpu: eglMakeCurrent failed (") + egl_error_name(eglGetError()) + ")");
}

void GlComputeContext::finish() { glFinish(); }

bool GlComputeContext::has_extension(const std::string& name) const {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (e != nullptr && name == e) return true;
  }
  return false;
}

std::optional<MemoryInfo> GlComputeContext::memory_info() const {
  // Tokens of the two extensions (not in glcorearb.h).
  constexpr GLenum kNvxDedicated = 0x9047, kNvxAvailable = 0x9049, kAtiVboFree = 0x87FB;
  if (has_extension("GL_NVX_gpu_memory_info")) {
    GLint total = 0, free = 0;
    glGetIntegerv(kNvxDedicated, &total);
    glGetIntegerv(kNvxAvailable, &free);
    return MemoryInfo{free, total, "GL_NVX_gpu_memory_info"};
  }
  if (has_extension("GL_ATI_meminfo")) {
    GLint v[4] = {};
    glGetIntegerv(kAtiVboFree, v);
    return MemoryInfo{v[0], 0, "GL_ATI_meminfo"};
  }
  return std::nullopt;
}

}  // namespace shoal::gpu
