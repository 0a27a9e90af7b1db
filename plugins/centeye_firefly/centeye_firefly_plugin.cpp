// ISensor plugin: the Centeye FireflySmall itself (paper Section II-B-1). Each
// tick the rendered world is shown on the stimulus display, then the chip
// is read through its bridge board (serial), directly on GPIO lines, or
// through the emulated board on a pty. Registered as hardware: runs that
// load it are paced in real time. Same keys as virtual_firefly, so the swap
// is `sensor.plugin: centeye_firefly`.

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>

#include "beeloop/core/plugin.hpp"
#include "beeloop/core/sensor_mount.hpp"
#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/hardware/firefly_device.hpp"
#include "beeloop/hardware/fpn_mask.hpp"
#include "beeloop/hardware/frame_clock.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/stimulus_display.hpp"
#include "centeye_firefly_settings.hpp"

namespace {

namespace hw = beeloop::hardware;
namespace fw = beeloop::firmware;
namespace cf = beeloop::centeye_firefly;
using cf::kNaN;

class CenteyeFireflyPlugin final : public beeloop::ISensor {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    mount_ = beeloop::ReadSensorMount(p);
    device_.reset();  // a new configuration opens the device afresh at Start
    settings_ = cf::ReadSettings(p);
    stimulus_ = {};  // closes an earlier window before a new one opens
    stimulus_ = cf::OpenStimulus(&settings_);
    fpn_ = cf::LoadConfiguredFpnMask(settings_);
  }

  void DoStart() override {
    if (!device_ || device_failed_) {
      device_.reset();
      device_failed_ = false;
      // The emulated link's faults are drawn from the run's seed.
      settings_.device.emulated_faults.seed = context().seed;
      try {
        device_ = hw::FireflyDevice::Open(settings_.device);
      } catch (const std::exception& e) {
        device_.reset();
        throw beeloop::Error(fmt::format("{} sensor: {}", name(), e.what()));
      }
    }
    device_->ResetStats();  // per run: the calibration pans count on their own
    clock_ = hw::FrameClock(settings_.clock);
    consecutive_losses_ = 0;
    latency_sum_s_ = 0;
    latency_max_s_ = 0;
    delivered_ = 0;
    kept_on_board_ = 0;
  }

  beeloop::Pose DoMount() const override { return mount_; }
  beeloop::CameraSpec DoCamera() const override {
    beeloop::CameraSpec c;
    c.width_px = settings_.resolution_px;
    c.height_px = settings_.resolution_px;
    c.fov_deg = settings_.fov_deg;
    c.supersample = beeloop::ResolveSupersample(settings_.supersample, c.width_px, c.height_px);
    return c;
  }

  void DoCapture(double time_s, const beeloop::Pose& pose, beeloop::IEnvironment& environment,
                 beeloop::SensorFrame* frame) override {
    if (stimulus_.display) {
      environment.Render(DoCamera(), pose, &rgb_);
      stimulus_.display->Show(rgb_);
    }
    bool ok = false;
    try {
      ok = device_->Capture(&captured_, settings_.frame_timeout_s);
    } catch (const hw::HardwareError& e) {
      device_failed_ = true;  // gone: a later Start opens it again; its counts stay for metadata
      throw beeloop::Error(fmt::format("{} sensor at t = {} s: {}", name(), time_s, e.what()));
    }
    last_fresh_ = ok;
    if (!ok) {
      frame->loss = device_->last_loss();
      ++consecutive_losses_;
      if (consecutive_losses_ > settings_.max_consecutive_losses) {
        const hw::DeviceStats s = device_->stats();
        throw beeloop::Error(fmt::format(
            "{} sensor at t = {} s: {} frames lost in a row (limit max_consecutive_losses = {}; "
            "{} lost, {} link errors in all)",
            name(), time_s, consecutive_losses_, settings_.max_consecutive_losses, s.lost,
            s.link_errors));
      }
      frame->fresh = false;
      if (frame->image.empty()) {
        // Nothing good yet: a blank frame of the right size that the loop will not use.
        frame->image = beeloop::Image(settings_.device.mode.output_cols(),
                                      settings_.device.mode.output_rows(), 1);
      }
      return;
    }
    consecutive_losses_ = 0;
    if (frame->image.width() != captured_.cols || frame->image.height() != captured_.rows ||
        frame->image.channels() != 1) {
      frame->image = beeloop::Image(captured_.cols, captured_.rows, 1);
    }
    // Read on the board, its pixels kept there (board_flow's frame_every):
    // the image stays the last one sent, and the board's flow is the frame's.
    frame->image_on_device = captured_.pixels_kept;
    if (!captured_.pixels_kept) {
      if (fpn_) hw::ApplyFpnMask(*fpn_, captured_.pixels.data());
      std::copy(captured_.pixels.begin(), captured_.pixels.end(), frame->image.data());
    } else {
      ++kept_on_board_;
    }
    // The optics are known when this plugin shows the rendering itself: its
    // pinhole's fov_deg fills the resolution_px square of square physical
    // pixels read, so one focal length divided by each axis' binning. With
    // display none the bench shows its own stimulus and the lens is unknown.
    if (settings_.display != cf::Settings::Display::kNone) {
      const double focal_px =
          0.5 * settings_.resolution_px / std::tan(settings_.fov_deg * std::numbers::pi / 360.0);
      frame->focal_x_px = focal_px / settings_.device.mode.bin_cols;
      frame->focal_y_px = focal_px / settings_.device.mode.bin_rows;
    }
    // On the run's time axis: the first frame of this Start at its tick, then
    // each frame one checked interval after the previous fresh one (FrameClock).
    // With frame_interval nominal it stays NaN: flow then divides by the loop
    // periods between the two frames it used, a lost frame between them included.
    const hw::FrameTiming timing =
        clock_.Add(time_s, captured_.device_time_s, captured_.host_request_s);
    exposure_s_ = timing.exposure_s;
    if (settings_.measured_interval) frame->exposure_time_s = exposure_s_;
    // (A frame kept on the board is judged by its flow's confidence, not here.)
    frame->blind =
        !captured_.pixels_kept && CodeSpread(captured_.pixels) <= settings_.contrast_floor_codes;
    latency_sum_s_ += captured_.latency_s;
    latency_max_s_ = std::max(latency_max_s_, captured_.latency_s);
    ++delivered_;
  }

  /// The standard deviation of a frame's codes: 0 for a uniform frame.
  static double CodeSpread(const std::vector<std::uint8_t>& codes) {
    if (codes.empty()) return 0;
    double sum = 0, sum_sq = 0;
    for (const std::uint8_t c : codes) {
      sum += c;
      sum_sq += static_cast<double>(c) * c;
    }
    const double n = static_cast<double>(codes.size());
    const double mean = sum / n;
    return std::sqrt(std::max(0.0, sum_sq / n - mean * mean));
  }

  beeloop::SensorHealth DoHealth() const override {
    beeloop::SensorHealth h;
    if (!device_) return h;
    const hw::DeviceStats s = device_->stats();
    h.link_errors = s.link_errors;
    h.sequence_gaps = s.sequence_gaps;
    h.duplicates = s.duplicates;
    h.reordered = s.reordered;
    h.stale_frames = s.stale;
    h.clock_steps = clock_.counts().clock_steps;
    h.interval_fallbacks = clock_.counts().interval_fallbacks;
    h.catch_up_frames = clock_.counts().catch_up_frames;
    return h;
  }

  std::vector<std::string> DoRecordColumns() const override {
    return {"frame_fresh",       "frame_index", "exposure_s",
            "capture_latency_s", "frames_lost", "link_errors"};
  }
  void DoRecordValues(std::vector<double>* out) const override {
    const hw::DeviceStats s = device_ ? device_->stats() : hw::DeviceStats{};
    out->push_back(last_fresh_ ? 1 : 0);
    out->push_back(last_fresh_ ? captured_.frame_index : kNaN);
    out->push_back(last_fresh_ ? exposure_s_ : kNaN);
    out->push_back(last_fresh_ ? captured_.latency_s : kNaN);
    out->push_back(static_cast<double>(s.lost));
    out->push_back(static_cast<double>(s.link_errors));
  }

  /// docs/cost-models.md: the configured mode's superpixels, at the loop rate.
  beeloop::CostEstimate DoCost() const override {
    const double samples = static_cast<double>(settings_.device.mode.output_pixels());
    return {settings_.cost.Mass_mg(),
            settings_.cost.Power_mW(samples, 1.0 / context().loop_period_s)};
  }
  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    std::vector<beeloop::MetadataEntry> out = {
        {"transport", hw::ToString(settings_.device.transport), {}, 0, 0},
        {"output_px",
         "",
         {double(settings_.device.mode.output_cols()), double(settings_.device.mode.output_rows())},
         1,
         2},
        {"chip_region_rows_cols",
         "",
         {double(settings_.device.mode.first_row), double(settings_.device.mode.rows),
          double(settings_.device.mode.first_col), double(settings_.device.mode.cols)},
         1,
         4},
        {"display", stimulus_.display ? stimulus_.display->Describe() : "none", {}, 0, 0},
        {"fpn_mask", fpn_ ? hw::FpnMaskFileName(fpn_->mode) : "none", {}, 0, 0},
    };
    if (device_) {
      const hw::DeviceInfo& info = device_->info();
      const hw::DeviceStats s = device_->stats();
      out.push_back({"device", info.path, {}, 0, 0});
      out.push_back({"board", info.board, {}, 0, 0});
      out.push_back({"firmware", info.firmware_version, {}, 0, 0});
      out.push_back({"frames_delivered", "", {double(s.frames)}, 1, 1});
      out.push_back({"frames_lost", "", {double(s.lost)}, 1, 1});
      for (int k = 1; k < beeloop::kFrameLossKinds; ++k) {
        out.push_back({fmt::format("frames_lost_{}", beeloop::ToString(beeloop::FrameLoss(k))),
                       "",
                       {double(s.lost_by_kind[k])},
                       1,
                       1});
      }
      const beeloop::SensorHealth h = DoHealth();
      out.push_back({"link_errors", "", {double(h.link_errors)}, 1, 1});
      out.push_back({"sequence_gaps", "", {double(h.sequence_gaps)}, 1, 1});
      out.push_back({"duplicate_messages", "", {double(h.duplicates)}, 1, 1});
      out.push_back({"reordered_messages", "", {double(h.reordered)}, 1, 1});
      out.push_back({"stale_frames", "", {double(h.stale_frames)}, 1, 1});
      out.push_back({"clock_steps", "", {double(h.clock_steps)}, 1, 1});
      out.push_back({"interval_fallbacks", "", {double(h.interval_fallbacks)}, 1, 1});
      out.push_back({"catch_up_frames", "", {double(h.catch_up_frames)}, 1, 1});
      out.push_back({"capture_latency_mean_s",
                     "",
                     {delivered_ ? latency_sum_s_ / double(delivered_) : kNaN},
                     1,
                     1});
      out.push_back({"capture_latency_max_s", "", {latency_max_s_}, 1, 1});
      // Frames read by the board whose pixels it kept (board_flow's frame_every).
      out.push_back({"frames_kept_on_board", "", {double(kept_on_board_)}, 1, 1});
    }
    return out;
  }

  cf::Settings settings_;
  cf::StimulusParts stimulus_;
  std::unique_ptr<hw::FireflyDevice> device_;
  std::unique_ptr<hw::FpnMask> fpn_;
  bool device_failed_ = false;
  std::int64_t consecutive_losses_ = 0;
  bool last_fresh_ = false;
  hw::FrameClock clock_;   ///< this Start's frames on the run's time axis
  double exposure_s_ = 0;  ///< the last frame's exposure on the run's time axis
  double latency_sum_s_ = 0;
  double latency_max_s_ = 0;
  std::uint64_t delivered_ = 0;
  std::uint64_t kept_on_board_ = 0;  ///< of delivered_: read on the board, pixels kept there
  beeloop::Image rgb_;
  hw::CapturedFrame captured_;
  beeloop::Pose mount_;
};
BEELOOP_REGISTER_HARDWARE_CLASS(beeloop::ISensor, CenteyeFireflyPlugin, "centeye_firefly",
                                "Centeye FireflySmall: stimulus display, then the chip through "
                                "its bridge board, GPIO, or the emulated board",
                                cf::kCenteyeFireflyParams)

}  // namespace
