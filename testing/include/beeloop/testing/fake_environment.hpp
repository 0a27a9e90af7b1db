#pragma once
/// An IEnvironment for testing sensors without an OpenGL context: a flat wall
/// facing the bee, painted with the analytic texture of beeloop::flow, seen
/// through an exact pinhole camera (docs/frames.md), and a constant wind. A
/// sensor test knows what every pixel should show: moving the pose by d metres
/// along +X moves the wall d * focal_px / distance px to the left.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "beeloop/core/environment.hpp"
#include "beeloop/flow/synthetic.hpp"

namespace beeloop::testing {

struct FakeEnvironmentOptions {
  std::uint64_t texture_seed = 1;
  double wall_y_m = 1.0;               ///< the wall is the plane Y = wall_y_m, facing -Y
  double texture_px_per_m = 32.0;      ///< texture units per metre of wall
  Wind wind;                           ///< returned by WindAt at every time and place
  std::uint8_t behind_wall_level = 0;  ///< the grey of rays that miss the wall
};

/// Configured and started on construction, like an environment the scheduler
/// has started: Render and WindAt can be called at once. Counts renders.
class FakeEnvironment final : public IEnvironment {
 public:
  explicit FakeEnvironment(const FakeEnvironmentOptions& options = {})
      : options_(options), texture_(options.texture_seed) {
    set_name("fake_environment");
    Configure(ParameterSet());
    Start(RunContext());
  }

  /// The grey level (0..255, unrounded) of the wall at world (X, Z).
  [[nodiscard]] double WallLevel(double x_world_m, double z_world_m) const {
    // Image down is -Z at psi = 0, so the texture's +y runs down the wall.
    return std::clamp(texture_.Evaluate(x_world_m * options_.texture_px_per_m,
                                        -z_world_m * options_.texture_px_per_m),
                      0.0, 255.0);
  }
  /// Focal length in pixels of `camera` (the field of view spans the width).
  [[nodiscard]] static double FocalPx(const CameraSpec& camera) {
    return 0.5 * camera.width_px / std::tan(0.5 * camera.fov_deg * std::numbers::pi / 180.0);
  }

  [[nodiscard]] int render_count() const { return render_count_; }
  [[nodiscard]] const CameraSpec& last_camera() const { return last_camera_; }
  [[nodiscard]] const Pose& last_pose() const { return last_pose_; }

 private:
  void DoConfigure(const ParameterSet& /*params*/) override {}
  Wind DoWindAt(double /*time_s*/, const BodyState& /*body*/) override { return options_.wind; }

  void DoRender(const CameraSpec& camera, const Pose& pose, Image* rgb_out) override {
    ++render_count_;
    last_camera_ = camera;
    last_pose_ = pose;
    if (rgb_out->width() != camera.width_px || rgb_out->height() != camera.height_px ||
        rgb_out->channels() != 3) {
      *rgb_out = Image(camera.width_px, camera.height_px, 3);
    }
    const double f = FocalPx(camera);
    // The sensor's axes in the world: it looks along z, image up is x, image right is y.
    const Vec3 up = pose.orientation.AxisX(), right = pose.orientation.AxisY(),
               forward = pose.orientation.AxisZ();
    const Vec3& p = pose.position_world_m;
    const int n = camera.supersample;
    for (int v = 0; v < camera.height_px; ++v) {
      for (int u = 0; u < camera.width_px; ++u) {
        double sum = 0;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            // Camera ray (right a, down b) per unit distance along the optical axis.
            const double a = (u + (i + 0.5) / n - 0.5 * camera.width_px) / f;
            const double b = (v + (j + 0.5) / n - 0.5 * camera.height_px) / f;
            const Vec3 ray = forward + a * right - b * up;
            // Where the ray meets the wall plane Y = wall_y_m, if ahead of the camera.
            const double t = ray.y != 0 ? (options_.wall_y_m - p.y) / ray.y : -1;
            sum += t > 0 ? WallLevel(p.x + t * ray.x, p.z + t * ray.z) : options_.behind_wall_level;
          }
        }
        const auto level = static_cast<std::uint8_t>(std::lround(sum / (n * n)));
        for (int channel = 0; channel < 3; ++channel) rgb_out->at(u, v, channel) = level;
      }
    }
  }

  FakeEnvironmentOptions options_;
  flow::SyntheticTexture texture_;
  int render_count_ = 0;
  CameraSpec last_camera_;
  Pose last_pose_;
};

}  // namespace beeloop::testing
