#pragma once
/// Headless OpenGL 3.3 core renderer of a SceneDescription through EGL, into an
/// off-screen framebuffer (no window, no X). On a workstation it uses a GPU
/// through EGL_EXT_platform_device; without one, Mesa's surfaceless platform
/// (llvmpipe). Frames per docs/frames.md: the camera sits at the body centre,
/// looks along z_b, image up is x_b.

#include <Eigen/Core>
#include <memory>
#include <string>

#include "beeloop/core/image.hpp"
#include "beeloop/core/types.hpp"
#include "beeloop/environment/scene.hpp"

namespace beeloop::environment {

/// Which EGL platform to create the context on.
enum class Backend {
  kAuto,         ///< a non-software EGL device first, then Mesa surfaceless
  kDevice,       ///< EGL_EXT_platform_device only (any device, software included)
  kSurfaceless,  ///< EGL_PLATFORM_SURFACELESS_MESA only
};

/// How the supersampled frame is averaged down to the output resolution.
/// Both give identical bytes (exact integer box average, rounding half up).
enum class Downsample {
  kAuto,  ///< kCpu on a software renderer (llvmpipe), kGpu on real hardware
  kGpu,   ///< a second shader pass, then read back the small frame
  kCpu,   ///< read back the supersampled frame and average on the CPU (faster on llvmpipe)
};

/// The renderer never changes the process environment. Mesa's llvmpipe reads
/// LP_NUM_THREADS once, when the first EGL display is initialised; beeloop's
/// programs set it to 0 (all work on the calling thread) at start unless the
/// user has set it (docs/environment.md, "Threads"). A program of your own
/// that wants the same sets it before its first Renderer::Create.
struct RendererOptions {
  Backend backend = Backend::kAuto;
  Downsample downsample = Downsample::kAuto;
};

/// How a pixel integrates the scene over its area (CameraSpec::integration).
/// Both use supersample x supersample geometric samples per output pixel and give
/// point sampling at supersample 1.
enum class PixelIntegration {
  /// Shade all supersample x supersample point samples of a pixel and take their
  /// exact box average (integer sum, rounding half up). Textures are filtered
  /// bilinearly within the nearest mip level.
  kSupersample,
  /// Multisample anti-aliasing: render at resolution_px * ceil(supersample / 2)
  /// with 4 coverage samples per rendered pixel (GL's standard 4x pattern),
  /// resolve, then box-average ceil(supersample / 2)^2 rendered pixels exactly.
  /// Coverage (edges) is integrated at 2 x 2 samples per rendered pixel; the
  /// fragment shader runs once per rendered pixel and trilinear texture filtering
  /// integrates texture detail over its footprint. Cheap on a GPU; on llvmpipe
  /// it measured slower than kSupersample (docs/environment.md).
  kMultisample,
};

/// Largest output image side the renderer draws, px.
inline constexpr int kMaxResolutionPx = 4096;
/// Largest side of the supersampled framebuffer (side * supersample), px.
inline constexpr int kMaxFramebufferPx = 8192;

/// Pinhole camera with square pixels: full field of view across the image
/// width; the vertical one follows from the pixel geometry,
/// tan(fov_y / 2) = (height / width) tan(fov_deg / 2). Field of view and
/// supersample have the limits and defaults of every sensor's camera
/// (beeloop::CameraSpec, core/types.hpp).
struct CameraSpec {
  /// Image width (columns), [1, kMaxResolutionPx]; also the height unless height_px is set.
  int resolution_px = 64;
  /// Image height (rows), [1, kMaxResolutionPx]; 0 = resolution_px (a square image).
  int height_px = 0;
  /// Full angle across the image width, [beeloop::kMinFovDeg, beeloop::kMaxFovDeg].
  double fov_deg = beeloop::kDefaultFovDeg;
  /// Pixel integration: supersample x supersample samples per output pixel
  /// (1 = point sampling), [1, beeloop::kMaxSupersample], with each side *
  /// supersample <= kMaxFramebufferPx; how they are taken: `integration`.
  int supersample = beeloop::kDefaultSupersample;
  double near_m = 0.01;
  double far_m = 100.0;
  /// kSupersample by default: it is the faster one on llvmpipe.
  PixelIntegration integration = PixelIntegration::kSupersample;

  /// The image height in rows: height_px, or resolution_px when height_px is 0.
  [[nodiscard]] int rows() const { return height_px == 0 ? resolution_px : height_px; }
};

/// Where the camera is and how the body is oriented.
struct CameraPose {
  Eigen::Vector3d position_world_m = Eigen::Vector3d::Zero();
  /// Body axes in world coordinates as columns (x_b, y_b, z_b); must be a rotation.
  Eigen::Matrix3d rotation_world_body = HoverRotation();

  /// The planar pose of docs/frames.md: x_b = (sin psi, 0, cos psi),
  /// y_b = (cos psi, 0, -sin psi), z_b = +Y.
  [[nodiscard]] static CameraPose Planar(const Eigen::Vector3d& position_world_m, double psi_rad);
  /// Columns x_b = +Z, y_b = +X, z_b = +Y.
  [[nodiscard]] static Eigen::Matrix3d HoverRotation();
};

/// Renders a loaded scene. A Renderer owns an EGL context; it may be used from
/// any one thread at a time (Render makes its context current on the caller).
class Renderer final {
 public:
  /// Creates the context; throws std::runtime_error listing what was tried when
  /// no EGL platform gives an OpenGL 3.3 core context.
  [[nodiscard]] static std::unique_ptr<Renderer> Create(const RendererOptions& options = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  Renderer(Renderer&&) = delete;
  Renderer& operator=(Renderer&&) = delete;

  /// e.g. "EGL surfaceless (Mesa) | GL_RENDERER llvmpipe (LLVM 15.0.6, 256 bits) | GL_VENDOR Mesa".
  [[nodiscard]] std::string Description() const;
  /// "device" or "surfaceless".
  [[nodiscard]] std::string BackendName() const;
  [[nodiscard]] std::string GlRenderer() const;
  [[nodiscard]] std::string GlVendor() const;
  /// Whether frames are averaged down on the GPU (see Downsample).
  [[nodiscard]] bool DownsamplesOnGpu() const;

  /// Uploads the scene (replacing any previous one). Throws SceneError when an
  /// image or model cannot be read or is malformed.
  void LoadScene(const SceneDescription& scene);
  /// Number of triangles the loaded scene submits per frame before culling
  /// (sky excluded).
  [[nodiscard]] std::size_t SceneTriangleCount() const;

  /// RGB image, 3 channels, resolution_px wide and height_px (or resolution_px) high, row 0
  /// at the top.
  /// Throws std::invalid_argument for a bad spec or a pose that is not a rotation.
  [[nodiscard]] beeloop::Image Render(const CameraSpec& spec, const CameraPose& pose);
  /// Same, into `out` (reused without allocation when it already has the size).
  void RenderInto(const CameraSpec& spec, const CameraPose& pose, beeloop::Image& out);

  /// Releases the context from the calling thread so that another thread can
  /// render next (EGL lets a context be current on one thread only). Create,
  /// LoadScene and Render leave it current on the thread that called them.
  void ReleaseContext();

 private:
  struct Impl;
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace beeloop::environment
