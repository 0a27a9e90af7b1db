#pragma once
/// The centeye_firefly plugin's parameters and how they become a device
/// configuration: shared by the plugin and by `beeloop hardware` (probe,
/// fpn), so that a bench check reads a config exactly as a run does.

#include <limits>
#include <memory>

#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/core/sensor_mount.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/firefly_device.hpp"
#include "beeloop/hardware/fpn_mask.hpp"
#include "beeloop/hardware/frame_clock.hpp"
#include "beeloop/hardware/stimulus_display.hpp"
#include "beeloop/hardware/x11_display.hpp"
#include "beeloop/sensors/firefly_cost.hpp"
#include "beeloop/sensors/firefly_model.hpp"
#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::centeye_firefly {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A macro's value as a string literal: the default of `baud` is the link's
// agreed rate (BEELOOP_LINK_BAUD, beeloop/firmware/protocol.hpp).
#define BEELOOP_FIREFLY_STRINGIFY_(x) #x
#define BEELOOP_FIREFLY_STRINGIFY(x) BEELOOP_FIREFLY_STRINGIFY_(x)

inline constexpr beeloop::ParamSpec kCenteyeFireflyOwnParams[] = {
    {"resolution_px", beeloop::ParamType::kInt, "px", "64", 16, sensors::kChipRows, nullptr,
     "Side of the centred square of physical pixels read (a multiple of 16, <= 128); the "
     "rendering is shown to fill it"},
    {"fov_deg", beeloop::ParamType::kDouble, "deg", "90", beeloop::kMinFovDeg, beeloop::kMaxFovDeg,
     nullptr, "Field of view of the rendering shown on the display (the pinhole the paper models)"},
    {"supersample", beeloop::ParamType::kInt, "", "0", beeloop::kSupersampleBySize,
     beeloop::kMaxSupersample, nullptr,
     "Pixel integration of the rendering shown: samples per display pixel along each axis; 0 = "
     "by size, as the virtual sensor (3 under 128 px, 2 from 128 px)"},
    {"bin_rows", beeloop::ParamType::kInt, "px", "1", sensors::kMinBinning, sensors::kMaxBinning,
     nullptr, "Superpixel binning M (1, 2, 4, 8), set on the chip by VSW"},
    {"bin_cols", beeloop::ParamType::kInt, "px", "1", sensors::kMinBinning, sensors::kMaxBinning,
     nullptr, "Superpixel binning N (1, 2, 4, 8), set on the chip by HSW"},
    {"transport", beeloop::ParamType::kString, "", "emulated", kNaN, kNaN,
     "emulated|serial|gpio|emulated_gpio",
     "How the chip is reached: the emulated board on a pty, a bridge board on a serial port, "
     "this host's GPIO lines, or the GPIO driver over an emulated GPIO chip"},
    {"device", beeloop::ParamType::kString, "", "/dev/ttyACM0", kNaN, kNaN, nullptr,
     "Serial device of the bridge board (transport serial)"},
    {"baud", beeloop::ParamType::kInt, "baud", BEELOOP_FIREFLY_STRINGIFY(BEELOOP_LINK_BAUD), 9600,
     4000000, nullptr,
     "Serial line rate (transport serial; a pty ignores it). The board reports its own at "
     "identify; a different one is refused"},
    {"gpio_chip", beeloop::ParamType::kString, "", "/dev/gpiochip0", kNaN, kNaN, nullptr,
     "GPIO character device (transport gpio)"},
    {"gpio_data_lines", beeloop::ParamType::kDoubleList, "", "[0, 1, 2, 3, 4, 5, 6, 7]", 0, 511,
     nullptr, "Line offsets of D0..D7 on gpio_chip (transport gpio)"},
    {"gpio_wnr_line", beeloop::ParamType::kInt, "", "8", 0, 511, nullptr,
     "Line offset of WNR (transport gpio)"},
    {"gpio_cs_line", beeloop::ParamType::kInt, "", "9", 0, 511, nullptr,
     "Line offset of CS (transport gpio)"},
    {"display", beeloop::ParamType::kString, "", "offscreen", kNaN, kNaN, "offscreen|x11|none",
     "Stimulus display: offscreen (in memory, for the emulated chip), x11 (a fullscreen window "
     "on an X display; the emulated chip reads the screen back), none (the bench shows its own)"},
    {"display_name", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "X display for display x11 (\":0\"); empty: the DISPLAY environment variable"},
    {"display_output", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "XRandR output (monitor) to go fullscreen on (\"HDMI-1\"); empty: the first connected"},
    {"display_rect_px", beeloop::ParamType::kDoubleList, "px", "[]", 0, 65535, nullptr,
     "Where the rendering lands on that output: [x, y, width, height] (aligned with the "
     "sensor's active area); empty: the largest centred square"},
    {"display_fullscreen", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "display x11: a borderless window over the whole output (false: an ordinary window)"},
    {"display_vsync", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "display x11: show each frame at the monitor's next vertical blank (no tearing; a loop "
     "faster than the refresh waits for it); false: at once (may tear)"},
    {"frame_timeout_s", beeloop::ParamType::kDouble, "s", "0.05", 0.001, 10, nullptr,
     "Longest wait for a frame before it counts as lost"},
    {"frame_interval", beeloop::ParamType::kString, "", "measured", kNaN, kNaN, "measured|nominal",
     "What flow divides by: the device's measured interval between the two frames it used "
     "(checked against the ticks' and the host's clocks), or the loop period (the interval the "
     "displayed world moved by per tick)"},
    {"frame_interval_tolerance", beeloop::ParamType::kDouble, "", "0.5", 0.01, 10, nullptr,
     "A measured interval further than this fraction from the ticks' between the same two "
     "frames is not believed: the ticks' is used and the frame counted (interval_fallbacks; "
     "catch_up_frames when short)"},
    {"clock_step_tolerance_s", beeloop::ParamType::kDouble, "s", "0.005", 1e-5, 10, nullptr,
     "A frame whose device-minus-host clock offset leaves its drift-tracking fit by more than "
     "this, or whose timestamp does not increase, is a clock step: its interval is the host's "
     "(clock_steps)"},
    {"contrast_floor_codes", beeloop::ParamType::kDouble, "ADC codes", "2", 0, 128, nullptr,
     "A frame whose codes' standard deviation is at or under this has no usable texture: it "
     "is delivered flagged blind, and its flow handed on with zero confidence"},
    {"max_consecutive_losses", beeloop::ParamType::kInt, "", "10", 0, 100000, nullptr,
     "Lost frames in a row that end the run (the flow is held over shorter gaps)"},
    {"connect_timeout_s", beeloop::ParamType::kDouble, "s", "1", 0.01, 60, nullptr,
     "Longest wait for the board's answer to identify and set-mode"},
    {"fpn_mask_dir", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "Folder of fixed-pattern masks by mode (beeloop hardware fpn writes them); empty: none"},
    {"lut", beeloop::ParamType::kString, "", "\"\"", kNaN, kNaN, nullptr,
     "Emulated chip: intensity LUT; empty = the synthetic default"},
    {"emulator.chip_present", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "Emulated bench: false leaves the bus empty (the probe must fail)"},
    {"emulator.chip_seed", beeloop::ParamType::kInt, "", "1", 0, 1e15, nullptr,
     "Emulated chip: seed of its fixed pattern (one value per chip)"},
    {"emulator.fpn_offset_sigma_codes", beeloop::ParamType::kDouble, "ADC codes", "0", 0,
     sensors::kMaxNoiseSigmaCodes, nullptr, "Emulated chip: fixed-pattern offset noise"},
    {"emulator.fpn_gain_sigma", beeloop::ParamType::kDouble, "", "0", 0, sensors::kMaxFpnGainSigma,
     nullptr, "Emulated chip: fixed-pattern relative gain mismatch"},
    {"emulator.temporal_noise_sigma_codes", beeloop::ParamType::kDouble, "ADC codes", "0", 0,
     sensors::kMaxNoiseSigmaCodes, nullptr, "Emulated chip: temporal read noise per frame"},
    {"emulator.lens_offset_px", beeloop::ParamType::kDoubleList, "px", "[0, 0]", -64, 64, nullptr,
     "Emulated lens: the image lands shifted by [dx, dy] output pixels (misalignment)"},
    {"emulator.lens_scale", beeloop::ParamType::kDouble, "", "1", 0.5, 2, nullptr,
     "Emulated lens: magnification of the displayed image about the region's centre"},
    {"emulator.lens_blur_sigma_px", beeloop::ParamType::kDouble, "px", "0", 0, 8, nullptr,
     "Emulated lens: Gaussian blur, output pixels (0: in focus)"},
    {"emulator.display_lag_s", beeloop::ParamType::kDouble, "s", "0", 0, 1, nullptr,
     "Emulated bench, offscreen display: how long a shown frame takes to reach the lens (an "
     "LCD's response; what `beeloop calibrate latency` measures)"},
    {"emulator.byte_drop_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a byte from the board is lost"},
    {"emulator.bit_flip_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a byte from the board has a bit flipped"},
    {"emulator.garbage_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a random byte is inserted"},
    {"emulator.stall_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability per message that the board stalls"},
    {"emulator.stall_s", beeloop::ParamType::kDouble, "s", "0.05", 0, 10, nullptr,
     "Emulated link: length of a stall"},
    {"emulator.disconnect_after_s", beeloop::ParamType::kDouble, "s", "-1", -1, 1e6, nullptr,
     "Emulated link: the board goes away this long after it powers up (-1: never)"},
    {"emulator.frame_loss_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability that a frame arrives corrupted (its checksum fails: it is lost)"},
    {"emulator.clock_step_at_frame", beeloop::ParamType::kInt, "", "-1", -1, 1e12, nullptr,
     "Emulated board: from this frame index on its timestamps are off by emulator.clock_step_s "
     "(-1: never)"},
    {"emulator.clock_step_s", beeloop::ParamType::kDouble, "s", "0", -1e3, 1e3, nullptr,
     "Emulated board: the size of that clock step (negative: back)"},
    {"emulator.uniform_from_frame", beeloop::ParamType::kInt, "", "-1", -1, 1e12, nullptr,
     "Emulated board: from this frame index on, emulator.uniform_frames frames have every pixel "
     "at emulator.uniform_value (-1: never)"},
    {"emulator.uniform_frames", beeloop::ParamType::kInt, "", "0", 0, 1e12, nullptr,
     "Emulated board: how many uniform frames"},
    {"emulator.uniform_value", beeloop::ParamType::kInt, "ADC codes", "255", 0, 255, nullptr,
     "Emulated board: their code (0: a covered lens; 255: a saturated chip, a bus reading 0xFF)"},
    {"emulator.baud", beeloop::ParamType::kInt, "baud", "0", 0, 6553500, nullptr,
     "Emulated board: the UART rate it reports at identify (0: the host's baud)"},
    {"emulator.gpio_bias_supported", beeloop::ParamType::kBool, "", "true", kNaN, kNaN, nullptr,
     "Emulated GPIO chip: false ignores the host's pull-ups, so an empty bus floats"},
    {"emulator.gpio_read_error_every", beeloop::ParamType::kInt, "", "0", 0, 1e12, nullptr,
     "Emulated GPIO chip: every Nth read of D0-D7 fails with EIO (0: never)"},
};

/// With the cost model's (the same as virtual_firefly's: docs/cost-models.md).
inline constexpr auto kCenteyeFireflyParams = beeloop::JoinParams(
    kCenteyeFireflyOwnParams, sensors::kFireflyCostParams, beeloop::kSensorMountParams);

/// Everything the plugin reads from its parameters.
struct Settings {
  hardware::DeviceConfig device;  ///< device.display is left null: see MakeDisplay
  int resolution_px = 64;
  double fov_deg = beeloop::kDefaultFovDeg;
  int supersample = beeloop::kSupersampleBySize;
  double frame_timeout_s = 0.05;
  std::int64_t max_consecutive_losses = 10;
  bool measured_interval = true;
  hardware::FrameClockConfig clock;  ///< how measured intervals are checked
  double contrast_floor_codes = 2;   ///< at or under: blind
  enum class Display { kOffscreen, kX11, kNone } display = Display::kOffscreen;
  hardware::X11DisplayConfig x11;
  double emulated_display_lag_s = 0;
  std::string fpn_mask;  ///< fixed-pattern mask file; empty: none
  /// The intensity LUT of `lut`: the emulated chip's response, and the sensor
  /// model's when a bench is validated against it.
  std::shared_ptr<const sensors::IntensityLut> lut;
  sensors::FireflyCostModel cost;
};

/// Reads and cross-checks the parameters. Throws beeloop::ParameterError
/// naming the key (the framework adds file and line).
[[nodiscard]] Settings ReadSettings(const ParameterSet& p);

/// The fixed-pattern mask `fpn_mask_dir` holds for the configured mode, or
/// null when none is configured. Throws ParameterError("fpn_mask_dir") when
/// the folder has no mask for the mode (the message says how to make one).
[[nodiscard]] std::unique_ptr<hardware::FpnMask> LoadConfiguredFpnMask(const Settings& settings);

/// The stimulus display a configuration asks for, and what the emulated
/// chip's lens sees of it (the offscreen frame, or the X screen read back).
struct StimulusParts {
  std::unique_ptr<hardware::StimulusDisplay> display;  ///< null for display none
  std::unique_ptr<hardware::IrradianceSource> screen;  ///< the X screen reader, if any
  const hardware::IrradianceSource* source = nullptr;  ///< what the emulated chip sees
};

/// Opens the display and points settings->device.display at what the
/// emulated chip sees. Throws ParameterError("display_name") when the X
/// display cannot be opened (the message names it and DISPLAY).
[[nodiscard]] StimulusParts OpenStimulus(Settings* settings);

}  // namespace beeloop::centeye_firefly
