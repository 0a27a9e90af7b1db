#pragma once
#include "beeloop/core/component.hpp"

namespace beeloop {

/// An optical-flow estimator reduced to one flow vector per frame.
/// Stateful: it remembers the previous frame. The first frame after Start
/// gives zero flow with zero confidence.
class IFlow : public Component {
 public:
  static constexpr const char* kSlot = "flow";

  /// Flow in px/s (image axes, docs/frames.md) between the previous frame and
  /// this one. Never NaN or infinite: the framework checks.
  [[nodiscard]] FlowEstimate Step(const SensorFrame& frame);

  /// The per-pixel field behind the last Step, or nullptr when the plugin
  /// does not compute one (or was not configured to keep it).
  [[nodiscard]] const DenseFlowField* DenseField() const { return DoDenseField(); }

  /// Whether Step takes a frame whose pixels stayed on its device
  /// (SensorFrame::image_on_device): a flow the device itself computes, as
  /// `board_flow` on board. Step refuses such a frame, with an error naming
  /// the plugin, to any plugin that answers false (the default).
  [[nodiscard]] bool TakesFramesOnDevice() const { return DoTakesFramesOnDevice(); }

 private:
  virtual FlowEstimate DoStep(const SensorFrame& frame) = 0;
  virtual const DenseFlowField* DoDenseField() const { return nullptr; }
  virtual bool DoTakesFramesOnDevice() const { return false; }
};

}  // namespace beeloop
