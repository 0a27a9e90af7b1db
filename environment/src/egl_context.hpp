#pragma once
// Headless EGL context creation (internal to the renderer).

#include <EGL/egl.h>

#include <string>

namespace beeloop::environment::detail {

enum class EglPlatform { kDevice, kSurfaceless };

/// An OpenGL 3.3 core context with no surface.
class EglContext {
 public:
  /// `allow_device`/`allow_software_device`/`allow_surfaceless` select what is tried,
  /// in that order. Throws std::runtime_error listing each attempt on failure.
  EglContext(bool allow_device, bool allow_software_device, bool allow_surfaceless);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  /// Makes the context current on the calling thread if it is not already.
  void MakeCurrent() const;
  /// Releases the context if it is current on the calling thread.
  void Release() const;
  [[nodiscard]] EglPlatform platform() const { return platform_; }
  /// e.g. "EGL device (EGL_MESA_device_software)" or "EGL surfaceless (Mesa)".
  [[nodiscard]] const std::string& description() const { return description_; }

 private:
  bool TryDisplay(EGLDisplay display, std::string& error);

  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EglPlatform platform_ = EglPlatform::kSurfaceless;
  std::string description_;
};

}  // namespace beeloop::environment::detail
