#include "gpu/gl_context.hpp"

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

const char* egl_error_name(int code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT:
      return "EGL_BAD_DEVICE_EXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    default:
      return "unknown EGL error";
  }
}

namespace {

// The surfaceless candidate's name while it is Mesa's EGL that implements it.
constexpr const char* kSurfacelessName = "Mesa surfaceless platform";

// EGL displays are per-device singletons: two contexts on one device share one EGLDisplay, and
// eglTerminate would destroy the other's context. Count users and terminate with the last one.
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

struct Attempt {
  EGLContext context = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;
  bool fp64 = false;
  std::string why;  // the step that failed, when context is EGL_NO_CONTEXT
};

bool gl_lists(std::string_view name) {
  GLint n = 0;
  glGetIntegerv(GL_NUM_EXTENSIONS, &n);
  for (GLint i = 0; i < n; ++i) {
    const auto* e = reinterpret_cast<const char*>(glGetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (e != nullptr && std::string_view(e) == name) return true;
  }
  return false;
}

// Tries one display: a GL 4.3 core context, current (fp64 too for kCompute). On failure returns
// the reason (and leaves nothing behind) so the caller can try the next device.
Attempt try_display(EGLDisplay dpy, ContextNeeds needs) {
  Attempt a;
  auto egl_failed = [&](const std::string& step) { a.why = step + " failed (" + egl_error_name(eglGetError()) + ")"; };
  if (eglInitialize(dpy, nullptr, nullptr) != EGL_TRUE) {
    egl_failed("eglInitialize");
    return a;
  }
  {
    std::lock_guard lock(g_mutex);
    ++g_users[dpy];
  }
  auto give_up = [&] {
    if (a.context != EGL_NO_CONTEXT) {
      eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      if (a.surface != EGL_NO_SURFACE) eglDestroySurface(dpy, a.surface);
      eglDestroyContext(dpy, a.context);
    }
    a.context = EGL_NO_CONTEXT;
    a.surface = EGL_NO_SURFACE;
    unref(dpy);
    return a;
  };
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    egl_failed("eglBindAPI(EGL_OPENGL_API)");
    return give_up();
  }
  const char* exts = eglQueryString(dpy, EGL_EXTENSIONS);
  const bool surfaceless = listed(exts, "EGL_KHR_surfaceless_context");
  const bool no_config = surfaceless && listed(exts, "EGL_KHR_no_config_context");
  EGLConfig config = EGL_NO_CONFIG_KHR;
  if (!no_config) {
    // Drawing goes into our own framebuffer objects, so the config only has to allow desktop GL
    // (and a pbuffer where surfaceless contexts are not supported).
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, surfaceless ? 0 : EGL_PBUFFER_BIT,
                              EGL_NONE};
    EGLint n = 0;
    if (eglChooseConfig(dpy, attribs, &config, 1, &n) != EGL_TRUE || n < 1) {
      if (eglGetError() == EGL_SUCCESS)
        a.why = "eglChooseConfig found no desktop-GL config";
      else
        egl_failed("eglChooseConfig");
      return give_up();
    }
  }
  const EGLint attribs[] = {
      EGL_CONTEXT_MAJOR_VERSION,           4,       EGL_CONTEXT_MINOR_VERSION, 3, EGL_CONTEXT_OPENGL_PROFILE_MASK,
      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  a.context = eglCreateContext(dpy, config, EGL_NO_CONTEXT, attribs);
  if (a.context == EGL_NO_CONTEXT) {
    egl_failed("eglCreateContext(OpenGL 4.3 core)");
    return give_up();
  }
  if (!surfaceless) {
    const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    a.surface = eglCreatePbufferSurface(dpy, config, pb);
    if (a.surface == EGL_NO_SURFACE) {
      egl_failed("eglCreatePbufferSurface");
      return give_up();
    }
  }
  if (eglMakeCurrent(dpy, a.surface, a.surface, a.context) != EGL_TRUE) {
    egl_failed("eglMakeCurrent");
    return give_up();
  }
  GLint major = 0, minor = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  a.fp64 = gl_lists("GL_ARB_gpu_shader_fp64");
  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const std::string v = version != nullptr ? version : "(null)";
  if (major * 10 + minor < 43) {
    a.why = "GL_VERSION " + v + " is below 4.3 (no compute shaders)";
    return give_up();
  }
  if (needs == ContextNeeds::kCompute && !a.fp64) {
    a.why = "GL_VERSION " + v + " lacks GL_ARB_gpu_shader_fp64";
    return give_up();
  }
  return a;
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

EglPlatforms egl_platforms() {
  EglPlatforms out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  out.client_extensions = client != nullptr ? client : "";
  // EGL_EXT_device_base is the older extension that EGL_EXT_device_enumeration and
  // EGL_EXT_device_query were split from: it provides eglQueryDevicesEXT and
  // eglQueryDeviceStringEXT too (NVIDIA's EGL may list only it).
  out.can_enumerate = (listed(client, "EGL_EXT_device_enumeration") || listed(client, "EGL_EXT_device_base")) &&
                      listed(client, "EGL_EXT_platform_device");
  out.surfaceless = listed(client, "EGL_MESA_platform_surfaceless");
  if (!out.can_enumerate) return out;
  auto query_devices = load<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
  auto query_string = load<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
  EGLint count = 0;
  if (query_devices == nullptr || query_devices(0, nullptr, &count) != EGL_TRUE) return out;
  std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
  if (count > 0 && query_devices(count, devices.data(), &count) != EGL_TRUE) return out;
  for (EGLint i = 0; i < count; ++i)
    out.devices.push_back(device_name(devices[static_cast<std::size_t>(i)], query_string));
  return out;
}

GlContext::GlContext(ContextNeeds needs)
    : GlContext(needs, [] {
        const char* env = std::getenv(kEglDeviceEnv);
        return std::string(env != nullptr ? env : "");
      }()) {}

GlContext::GlContext(ContextNeeds needs, const std::string& choice) {
  const std::string prefix = needs == ContextNeeds::kCompute ? "gpu: no usable OpenGL 4.3 core context with fp64"
                                                             : "gpu: no usable OpenGL 4.3 core context";
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client == nullptr)
    throw GpuError(prefix + ": EGL has no client extensions (no EGL 1.5 / EGL_EXT_client_extensions)");
  auto get_platform_display = load<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (get_platform_display == nullptr || !listed(client, "EGL_EXT_platform_base"))
    throw GpuError(prefix + ": eglGetPlatformDisplayEXT unavailable (no EGL_EXT_platform_base)");

  const bool want_surfaceless = choice == "surfaceless";
  long want = -1;
  if (!choice.empty() && !want_surfaceless) {
    char* end = nullptr;
    want = std::strtol(choice.c_str(), &end, 10);
    if (end == choice.c_str() || *end != '\0' || want < 0)
      throw GpuError(std::string("gpu: ") + kEglDeviceEnv + "='" + choice +
                     "' is neither a device index nor 'surfaceless'");
  }
  std::vector<Candidate> candidates;
  // EGL_EXT_device_base implies enumeration and query (see egl_platforms).
  const bool can_enumerate = (listed(client, "EGL_EXT_device_enumeration") || listed(client, "EGL_EXT_device_base")) &&
                             listed(client, "EGL_EXT_platform_device");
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
    throw GpuError(
        std::string("gpu: ") + kEglDeviceEnv + "=" + choice +
        " but EGL_EXT_device_enumeration (or EGL_EXT_device_base) / EGL_EXT_platform_device are unavailable");
  }
  if (want < 0 && listed(client, "EGL_MESA_platform_surfaceless"))
    candidates.push_back(
        {get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr), kSurfacelessName});
  if (candidates.empty())
    throw GpuError(prefix + (want_surfaceless ? ": surfaceless requested but EGL_MESA_platform_surfaceless unavailable"
                                              : ": no EGL device and no Mesa surfaceless platform"));
  std::string tried;
  for (const Candidate& c : candidates) {
    Attempt a;
    if (c.display == EGL_NO_DISPLAY)
      a.why = "eglGetPlatformDisplayEXT failed";
    else
      a = try_display(c.display, needs);
    if (a.context != EGL_NO_CONTEXT) {
      display_ = c.display;
      context_ = a.context;
      surface_ = a.surface;
      fp64_ = a.fp64;
      device_ = c.description;
      break;
    }
    tried += (tried.empty() ? "" : "; ") + c.description + ": " + a.why;
  }
  if (context_ == nullptr) throw GpuError(prefix + ": " + tried);
  const char* egl_vendor = eglQueryString(static_cast<EGLDisplay>(display_), EGL_VENDOR);
  egl_vendor_ = egl_vendor != nullptr ? egl_vendor : "?";
  const char* egl_version = eglQueryString(static_cast<EGLDisplay>(display_), EGL_VERSION);
  egl_version_ = egl_version != nullptr ? egl_version : "?";
  // The surfaceless platform is Mesa's extension, but glvnd may hand it to another vendor's EGL
  // (NVIDIA's implements it too): name the implementation that answered.
  if (device_ == kSurfacelessName && egl_vendor_.find("Mesa") == std::string::npos)
    device_ = "surfaceless platform (EGL_MESA_platform_surfaceless) of " + egl_vendor_ + ", EGL " + egl_version_;
  GLint major = 0, minor = 0, profile = 0;
  glGetIntegerv(GL_MAJOR_VERSION, &major);
  glGetIntegerv(GL_MINOR_VERSION, &minor);
  glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  version_number_ = major * 10 + minor;
  core_profile_ = (profile & GL_CONTEXT_CORE_PROFILE_BIT) != 0;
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

GlContext::~GlContext() { release(); }

void GlContext::release() {
  if (context_ == nullptr) return;
  auto* dpy = static_cast<EGLDisplay>(display_);
  if (eglGetCurrentContext() == context_) eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (surface_ != nullptr) eglDestroySurface(dpy, static_cast<EGLSurface>(surface_));
  eglDestroyContext(dpy, static_cast<EGLContext>(context_));
  context_ = nullptr;
  unref(dpy);
}

void GlContext::make_current() {
  if (eglGetCurrentContext() == context_) return;
  auto* surface = static_cast<EGLSurface>(surface_);
  if (eglMakeCurrent(static_cast<EGLDisplay>(display_), surface, surface, static_cast<EGLContext>(context_)) !=
      EGL_TRUE)
    throw GpuError(std::string("gpu: eglMakeCurrent failed (") + egl_error_name(eglGetError()) + ")");
}

void GlContext::finish() { glFinish(); }

bool GlContext::has_extension(const std::string& name) const { return gl_lists(name); }

bool GlContext::is_software() const {
  return renderer_.find("llvmpipe") != std::string::npos || renderer_.find("softpipe") != std::string::npos;
}

std::optional<MemoryInfo> GlContext::memory_info() const {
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

namespace shoal::gpu {

std::shared_ptr<GlContext> shared_context(ContextNeeds needs) {
  static std::mutex mutex;
  static std::weak_ptr<GlContext> live;
  std::lock_guard lock(mutex);
  if (std::shared_ptr<GlContext> ctx = live.lock()) {
    if (needs == ContextNeeds::kCompute && !ctx->has_fp64())
      throw GpuError("gpu: no usable OpenGL 4.3 core context with fp64: " + ctx->device() + ": GL_VERSION " +
                     ctx->version() + " lacks GL_ARB_gpu_shader_fp64");
    ctx->make_current();
    return ctx;
  }
  auto ctx = std::make_shared<GlContext>(needs);
  live = ctx;
  return ctx;
}

}  // namespace shoal::gpu
