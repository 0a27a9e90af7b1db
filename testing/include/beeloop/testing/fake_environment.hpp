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
    const double c = std::cos(pose.psi_rad), s = std::sin(pose.psi_rad);
    const double depth_m = options_.wall_y_m - pose.y_world_m;
    const int n = camera.supersample;
    for (int v = 0; v < camera.height_px; ++v) {
      for (int u = 0; u < camera.width_px; ++u) {
        double sum = 0;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            // Camera ray (right a, down b) per unit depth; right is y_b, up is x_b.
            const double a = (u + (i + 0.5) / n - 0.5 * camera.width_px) / f;
            const double b = (v + (j + 0.5) / n - 0.5 * camera.height_px) / f;
            sum += depth_m > 0 ? WallLevel(pose.x_world_m + depth_m * (a * c - b * s),
                                           pose.z_world_m + depth_m * (-a * s - b * c))
                               : options_.behind_wall_level;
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
