#include "render/egl_context.hpp"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLES3/gl3.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "render/render_error.hpp"

namespace shoal::render {

const char* egl_error_name(int code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT: return "EGL_BAD_DEVICE_EXT";
    default: return "unknown EGL error";
  }
}

namespace {

// EGL displays are per-device singletons: two EglContexts on one device share one EGLDisplay, and
// eglTerminate would destroy the other's context. Count users and terminate with the last one.
std::mutex g_display_mutex;
std::map<EGLDisplay, int> g_display_users;

bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view all(list);
  std::size_t pos = 0;
  while ((pos = all.find(name, pos)) != std::string_view::npos) {
    const bool starts = pos == 0 || all[pos - 1] == ' ';
    const std::size_t end = pos + name.size();
    if (starts && (end == all.size() || all[end] == ' ')) return true;
    pos = end;
  }
  return false;
}

[[noreturn]] void fail(const std::string& step) {
  throw RenderError("EGL: " + step + " failed (" + egl_error_name(eglGetError()) + ")");
}

template <class F>
F load(const char* name) {
  return reinterpret_cast<F>(eglGetProcAddress(name));
}

struct Candidate {
  EGLDisplay display;
  std::string description;
};

// Tries to initialise one display and create a GLES 3.0 context on it; on failure returns the
// step and the EGL error name instead of throwing, so the caller can move on to the next device.
struct Attempt {
  EGLContext context = EGL_NO_CONTEXT;
  EGLSurface surface = EGL_NO_SURFACE;
  std::string error;
};

Attempt try_display(EGLDisplay dpy) {
  Attempt a;
  auto failed = [&](const std::string& step) {
    a.error = step + " failed (" + egl_error_name(eglGetError()) + ")";
    return a;
  };
  EGLint major = 0, minor = 0;
  if (eglInitialize(dpy, &major, &minor) != EGL_TRUE) return failed("eglInitialize");
  {
    std::lock_guard lock(g_display_mutex);
    ++g_display_users[dpy];
  }
  auto release = [&] {
    std::lock_guard lock(g_display_mutex);
    if (--g_display_users[dpy] == 0) {
      g_display_users.erase(dpy);
      eglTerminate(dpy);
    }
  };
  if (eglBindAPI(EGL_OPENGL_ES_API) != EGL_TRUE) {
    failed("eglBindAPI(EGL_OPENGL_ES_API)");
    release();
    return a;
  }
  const char* exts = eglQueryString(dpy, EGL_EXTENSIONS);
  const bool surfaceless = has_extension(exts, "EGL_KHR_surfaceless_context");
  const bool no_config = has_extension(exts, "EGL_KHR_no_config_context") && surfaceless;
  EGLConfig config = nullptr;  // EGL_NO_CONFIG_KHR
  if (!no_config) {
    // We render into our own framebuffer object, so the config only has to allow ES 3 (and a
    // pbuffer where surfaceless contexts are not supported).
    const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_ES3_BIT, EGL_SURFACE_TYPE,
                              surfaceless ? 0 : EGL_PBUFFER_BIT, EGL_NONE};
    EGLint n = 0;
    if (eglChooseConfig(dpy, attribs, &config, 1, &n) != EGL_TRUE || n < 1) {
      if (eglGetError() == EGL_SUCCESS) a.error = "eglChooseConfig failed (no ES 3 config)";
      else failed("eglChooseConfig");
      release();
      return a;
    }
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 0,
                                EGL_NONE};
  a.context = eglCreateContext(dpy, config, EGL_NO_CONTEXT, ctx_attribs);
  if (a.context == EGL_NO_CONTEXT) {
    failed("eglCreateContext(OpenGL ES 3.0)");
    release();
    return a;
  }
  if (!surfaceless) {
    const EGLint pb[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
    a.surface = eglCreatePbufferSurface(dpy, config, pb);
    if (a.surface == EGL_NO_SURFACE) {
      failed("eglCreatePbufferSurface");
      eglDestroyContext(dpy, a.context);
      a.context = EGL_NO_CONTEXT;
      release();
      return a;
    }
  }
  if (eglMakeCurrent(dpy, a.surface, a.surface, a.context) != EGL_TRUE) {
    failed("eglMakeCurrent");
    if (a.surface != EGL_NO_SURFACE) eglDestroySurface(dpy, a.surface);
    eglDestroyContext(dpy, a.context);
    a.context = EGL_NO_CONTEXT;
    a.surface = EGL_NO_SURFACE;
    release();
    return a;
  }
  return a;
}

std::string device_name(EGLDeviceEXT dev, PFNEGLQUERYDEVICESTRINGEXTPROC query_string) {
  if (query_string == nullptr) return "";
  const char* exts = query_string(dev, EGL_EXTENSIONS);
  if (has_extension(exts, "EGL_MESA_device_software")) return "EGL_MESA_device_software";
  if (has_extension(exts, "EGL_EXT_device_drm")) return "EGL_EXT_device_drm";
  if (has_extension(exts, "EGL_NV_device_cuda")) return "EGL_NV_device_cuda";
  return exts != nullptr ? std::string(exts).substr(0, 40) : "";
}

}  // namespace

EglContext::EglContext() {
  const char* client_exts = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client_exts == nullptr) fail("eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS)");
  auto get_platform_display = load<PFNEGLGETPLATFORMDISPLAYEXTPROC>("eglGetPlatformDisplayEXT");
  if (get_platform_display == nullptr || !has_extension(client_exts, "EGL_EXT_platform_base"))
    throw RenderError("EGL: eglGetPlatformDisplayEXT unavailable (no EGL_EXT_platform_base)");

  const char* env = std::getenv(kEglDeviceEnv);
  const std::string choice = env != nullptr ? env : "";
  const bool want_surfaceless = choice == "surfaceless";
  long want_index = -1;
  if (!choice.empty() && !want_surfaceless) {
    char* end = nullptr;
    want_index = std::strtol(choice.c_str(), &end, 10);
    if (end == choice.c_str() || *end != '\0' || want_index < 0)
      throw RenderError(std::string("EGL: ") + kEglDeviceEnv + "='" + choice +
                        "' is neither a device index nor 'surfaceless'");
  }

  std::vector<Candidate> candidates;
  const bool can_enumerate = has_extension(client_exts, "EGL_EXT_device_enumeration") &&
                             has_extension(client_exts, "EGL_EXT_platform_device");
  if (!want_surfaceless && can_enumerate) {
    auto query_devices = load<PFNEGLQUERYDEVICESEXTPROC>("eglQueryDevicesEXT");
    auto query_string = load<PFNEGLQUERYDEVICESTRINGEXTPROC>("eglQueryDeviceStringEXT");
    EGLint count = 0;
    if (query_devices == nullptr || query_devices(0, nullptr, &count) != EGL_TRUE)
      fail("eglQueryDevicesEXT");
    std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
    if (count > 0 && query_devices(count, devices.data(), &count) != EGL_TRUE)
      fail("eglQueryDevicesEXT");
    if (want_index >= count)
      throw RenderError(std::string("EGL: ") + kEglDeviceEnv + "=" + choice + " but only " +
                        std::to_string(count) + " EGL device(s) found");
    for (EGLint i = 0; i < count; ++i) {
      if (want_index >= 0 && i != want_index) continue;
      EGLDisplay dpy = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[static_cast<std::size_t>(i)], nullptr);
      if (dpy == EGL_NO_DISPLAY) {
        if (want_index >= 0) fail("eglGetPlatformDisplayEXT(device " + choice + ")");
        continue;
      }
      candidates.push_back({dpy, "device " + std::to_string(i) + " (" +
                                     device_name(devices[static_cast<std::size_t>(i)], query_string) + ")"});
    }
  } else if (want_index >= 0) {
    throw RenderError(std::string("EGL: ") + kEglDeviceEnv + "=" + choice +
                      " but EGL_EXT_device_enumeration/EGL_EXT_platform_device are unavailable");
  }
  // Mesa's surfaceless platform: the fallback when no device initialises (and the choice when
  // asked for), e.g. older Mesa without a software EGL device.
  if (want_index < 0 && has_extension(client_exts, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay dpy = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (dpy != EGL_NO_DISPLAY) candidates.push_back({dpy, "Mesa surfaceless platform"});
  }
  if (candidates.empty())
    throw RenderError(want_surfaceless
                          ? "EGL: surfaceless platform requested but EGL_MESA_platform_surfaceless unavailable"
                          : "EGL: no EGL device or surfaceless platform found");

  std::string errors;
  for (const Candidate& c : candidates) {
    Attempt a = try_display(c.display);
    if (a.context != EGL_NO_CONTEXT) {
      display_ = c.display;
      context_ = a.context;
      surface_ = a.surface;
      description_ = c.description;
      break;
    }
    errors += (errors.empty() ? "" : "; ") + c.description + ": " + a.error;
  }
  if (context_ == nullptr) throw RenderError("EGL: no usable display: " + errors);

  const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
  const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  renderer_ = renderer != nullptr ? renderer : "?";
  if (version == nullptr || std::string_view(version).substr(0, 12) != "OpenGL ES 3.") {
    const std::string v = version != nullptr ? version : "(null)";
    release();  // the destructor does not run for a constructor that throws
    throw RenderError("EGL: context on " + description_ + " is not OpenGL ES 3 (GL_VERSION " + v + ")");
  }
}

EglContext::~EglContext() { release(); }

void EglContext::release() {
  if (context_ == nullptr) return;
  auto* dpy = static_cast<EGLDisplay>(display_);
  if (eglGetCurrentContext() == context_) eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (surface_ != nullptr) eglDestroySurface(dpy, static_cast<EGLSurface>(surface_));
  eglDestroyContext(dpy, static_cast<EGLContext>(context_));
  context_ = nullptr;
  std::lock_guard lock(g_display_mutex);
  if (--g_display_users[dpy] == 0) {
    g_display_users.erase(dpy);
    eglTerminate(dpy);
  }
}

void EglContext::make_current() {
  if (eglGetCurrentContext() == context_) return;
  auto* s = static_cast<EGLSurface>(surface_);
  if (eglMakeCurrent(static_cast<EGLDisplay>(display_), s, s, static_cast<EGLContext>(context_)) != EGL_TRUE)
    fail("eglMakeCurrent");
}

}  // namespace shoal::render
