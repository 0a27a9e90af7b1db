#pragma once
#include "beeloop/core/component.hpp"

namespace beeloop {

/// The world: renders what a camera at a pose sees, and supplies the wind.
class IEnvironment : public Component {
 public:
  static constexpr const char* kSlot = "environment";

  /// Wind velocity (world frame, m/s) at time t_s where the body is.
  [[nodiscard]] Wind WindAt(double time_s, const BodyState& body);

  /// Render an RGB image (3 channels, camera.width_px x camera.height_px, row 0
  /// at the top) of the world seen from `pose` (docs/frames.md), already
  /// integrated over each pixel's area when camera.supersample > 1.
  void Render(const CameraSpec& camera, const Pose& pose, Image* rgb_out);

 private:
  virtual Wind DoWindAt(double time_s, const BodyState& body) = 0;
  virtual void DoRender(const CameraSpec& camera, const Pose& pose, Image* rgb_out) = 0;
};

}  // namespace beeloop
