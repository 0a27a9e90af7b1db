#include "egl_context.hpp"

#include <EGL/eglext.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>
#include <vector>

namespace beeloop::environment::detail {
namespace {

// EGL displays are shared per platform and native display: two renderers in one
// process get the same EGLDisplay, so eglTerminate may run only when the last one
// goes away.
std::mutex& DisplayMutex() {
  static std::mutex m;
  return m;
}
std::map<EGLDisplay, int>& DisplayUsers() {
  static std::map<EGLDisplay, int> users;
  return users;
}

bool HasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  const std::string s = std::string(" ") + list + " ";
  return s.find(" " + name + " ") != std::string::npos;
}

std::string EglErrorName(EGLint e) {
  switch (e) {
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
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    default:
      return "EGL error " + std::to_string(e);
  }
}

}  // namespace

bool EglContext::TryDisplay(EGLDisplay display, std::string& error) {
  if (display == EGL_NO_DISPLAY) {
    error = "no display (" + EglErrorName(eglGetError()) + ")";
    return false;
  }
  EGLint major = 0, minor = 0;
  std::lock_guard lock(DisplayMutex());
  if (eglInitialize(display, &major, &minor) != EGL_TRUE) {
    error = "eglInitialize failed (" + EglErrorName(eglGetError()) + ")";
    return false;
  }
  int& users = DisplayUsers()[display];
  auto give_up = [&](const std::string& why) {
    error = why + " (" + EglErrorName(eglGetError()) + ")";
    if (users == 0) {
      DisplayUsers().erase(display);
      eglTerminate(display);
    }
    return false;
  };
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) return give_up("eglBindAPI(EGL_OPENGL_API) failed");
  EGLConfig config = nullptr;
  EGLint count = 0;
  // The context never gets a surface; any config that renders desktop GL will do.
  const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, EGL_DONT_CARE,
                            EGL_NONE};
  if (eglChooseConfig(display, attribs, &config, 1, &count) != EGL_TRUE || count < 1) {
    return give_up("no EGL config with EGL_OPENGL_BIT");
  }
  const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                3,
                                EGL_CONTEXT_MINOR_VERSION,
                                3,
                                EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                EGL_NONE};
  EGLContext ctx = eglCreateContext(display, config, EGL_NO_CONTEXT, ctx_attribs);
  if (ctx == EGL_NO_CONTEXT) return give_up("eglCreateContext(OpenGL 3.3 core) failed");
  if (eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx) != EGL_TRUE) {
    // Read the error before eglDestroyContext resets it to EGL_SUCCESS.
    const std::string why =
        "eglMakeCurrent without a surface failed (" + EglErrorName(eglGetError()) + ")";
    eglDestroyContext(display, ctx);
    return give_up(why);
  }
  ++users;
  display_ = display;
  context_ = ctx;
  return true;
}

EglContext::EglContext(bool allow_device, bool allow_software_device, bool allow_surfaceless) {
  const char* client_ext = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  std::vector<std::string> tried;

  if (allow_device) {
    auto query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    auto query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
        eglGetProcAddress("eglQueryDeviceStringEXT"));
    if (!HasExtension(client_ext, "EGL_EXT_platform_device") || query_devices == nullptr ||
        query_device_string == nullptr || get_platform_display == nullptr) {
      tried.emplace_back("device platform: EGL_EXT_platform_device not available");
    } else {
      EGLint n = 0;
      query_devices(0, nullptr, &n);
      std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(std::max(n, 0)));
      if (n > 0) query_devices(n, devices.data(), &n);
      if (n <= 0) tried.emplace_back("device platform: no EGL devices");
      for (EGLint i = 0; i < n; ++i) {
        const char* dev_ext =
            query_device_string(devices[static_cast<std::size_t>(i)], EGL_EXTENSIONS);
        const bool software = HasExtension(dev_ext, "EGL_MESA_device_software");
        const std::string name = "device " + std::to_string(i) + (software ? " (software)" : "");
        if (software && !allow_software_device) {
          tried.push_back(name + ": skipped, software device");
          continue;
        }
        std::string error;
        EGLDisplay d = get_platform_display(EGL_PLATFORM_DEVICE_EXT,
                                            devices[static_cast<std::size_t>(i)], nullptr);
        if (TryDisplay(d, error)) {
          platform_ = EglPlatform::kDevice;
          description_ =
              "EGL device " + std::to_string(i) + (software ? " (EGL_MESA_device_software)" : "");
          return;
        }
        tried.push_back(name + ": " + error);
      }
    }
  }
  if (allow_surfaceless) {
    if (!HasExtension(client_ext, "EGL_MESA_platform_surfaceless") ||
        get_platform_display == nullptr) {
      tried.emplace_back("surfaceless: EGL_MESA_platform_surfaceless not available");
    } else {
      std::string error;
      EGLDisplay d = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA,
                                          reinterpret_cast<void*>(EGL_DEFAULT_DISPLAY), nullptr);
      if (TryDisplay(d, error)) {
        platform_ = EglPlatform::kSurfaceless;
        description_ = "EGL surfaceless (Mesa)";
        return;
      }
      tried.push_back("surfaceless: " + error);
    }
  }
  std::string msg = "Renderer: no headless OpenGL 3.3 core context could be created; tried:";
  for (const auto& t : tried) msg += "\n  " + t;
  if (tried.empty()) msg += " nothing (no backend allowed)";
  throw std::runtime_error(msg);
}

EglContext::~EglContext() {
  std::lock_guard lock(DisplayMutex());
  if (eglGetCurrentContext() == context_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  eglDestroyContext(display_, context_);
  auto it = DisplayUsers().find(display_);
  if (it != DisplayUsers().end() && --it->second == 0) {
    DisplayUsers().erase(it);
    eglTerminate(display_);
  }
}

void EglContext::Release() const {
  if (eglGetCurrentContext() == context_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
}

void EglContext::MakeCurrent() const {
  if (eglGetCurrentContext() == context_) return;
  if (eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) != EGL_TRUE) {
    throw std::runtime_error("Renderer: eglMakeCurrent failed (" + EglErrorName(eglGetError()) +
                             "); is the renderer current on another thread?");
  }
}

}  // namespace beeloop::environment::detail
