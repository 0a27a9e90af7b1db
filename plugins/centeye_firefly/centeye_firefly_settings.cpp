#include "centeye_firefly_settings.hpp"

#include <fmt/format.h>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/sensors/default_lut.hpp"
#include "beeloop/sensors/intensity_lut.hpp"

namespace beeloop::centeye_firefly {

namespace hw = beeloop::hardware;
namespace fw = beeloop::firmware;

// The sensor model's binning factors (the schema's and virtual_firefly's) are
// the chip's, whose switch encodings the firmware owns.
static_assert(
    [] {
      for (int f = -1; f <= 2 * sensors::kMaxBinning; ++f) {
        if (fw::IsBinningFactor(f) != sensors::IsBinningFactor(f)) return false;
      }
      return true;
    }(),
    "firmware and sensor model disagree on the binning factors");

Settings ReadSettings(const ParameterSet& p) {
  Settings s;
  s.resolution_px = static_cast<int>(p.GetInt("resolution_px"));
  const int m = static_cast<int>(p.GetInt("bin_rows"));
  const int n = static_cast<int>(p.GetInt("bin_cols"));
  if (s.resolution_px % 16 != 0) {
    throw ParameterError("resolution_px",
                         fmt::format("expected a multiple of 16 (the centred region must start on "
                                     "a binning switch group), found {}",
                                     s.resolution_px));
  }
  for (auto [key, v] : {std::pair{"bin_rows", m}, std::pair{"bin_cols", n}}) {
    if (!fw::IsBinningFactor(v)) {
      throw ParameterError(
          key, fmt::format("expected 1, 2, 4 or 8 (the chip's binning network), found {}", v));
    }
  }
  s.fov_deg = p.GetDouble("fov_deg");
  s.supersample = static_cast<int>(p.GetInt("supersample"));
  s.frame_timeout_s = p.GetDouble("frame_timeout_s");
  s.clock.interval_tolerance = p.GetDouble("frame_interval_tolerance");
  s.clock.clock_step_tolerance_s = p.GetDouble("clock_step_tolerance_s");
  s.contrast_floor_codes = p.GetDouble("contrast_floor_codes");
  s.max_consecutive_losses = p.GetInt("max_consecutive_losses");
  s.measured_interval =
      p.GetChoice<bool>("frame_interval", {{"measured", true}, {"nominal", false}});
  s.fpn_mask = p.GetString("fpn_mask_dir");

  hw::DeviceConfig& d = s.device;
  d.transport =
      p.GetChoice<hw::Transport>("transport", {{"serial", hw::Transport::kSerial},
                                               {"gpio", hw::Transport::kGpio},
                                               {"emulated", hw::Transport::kEmulated},
                                               {"emulated_gpio", hw::Transport::kEmulatedGpio}});
  d.serial_path = p.GetString("device");
  d.baud = static_cast<int>(p.GetInt("baud"));
  d.answer_timeout_s = p.GetDouble("connect_timeout_s");
  d.mode = fw::CentredSquareMode(s.resolution_px, m, n);
  d.gpio.chip_path = p.GetString("gpio_chip");
  const std::vector<double>& lines = p.GetDoubleList("gpio_data_lines");
  if (lines.size() != 8) {
    throw ParameterError("gpio_data_lines",
                         fmt::format("expected 8 line offsets (D0..D7), found {}", lines.size()));
  }
  for (int i = 0; i < 8; ++i) d.gpio.data[i] = static_cast<unsigned>(lines[i]);
  d.gpio.wnr = static_cast<unsigned>(p.GetInt("gpio_wnr_line"));
  d.gpio.cs = static_cast<unsigned>(p.GetInt("gpio_cs_line"));
  if (d.transport == hw::Transport::kGpio || d.transport == hw::Transport::kEmulatedGpio) {
    try {
      hw::ValidateGpioBusPins(d.gpio);
    } catch (const std::invalid_argument& e) {
      throw ParameterError("gpio_data_lines", e.what());
    }
  }

  s.display =
      p.GetChoice<Settings::Display>("display", {{"x11", Settings::Display::kX11},
                                                 {"none", Settings::Display::kNone},
                                                 {"offscreen", Settings::Display::kOffscreen}});
  if (!BEELOOP_HAVE_X11_DISPLAY && s.display == Settings::Display::kX11) {
    throw ParameterError(
        "display",
        "expected offscreen or none, found x11: this build has no X11 stimulus display (configured "
        "with -DBEELOOP_WITH_X11=OFF); configure with -DBEELOOP_WITH_X11=ON (needs libx11-dev, "
        "libxrandr-dev, libxext-dev, libxpresent-dev) to show the world on a monitor");
  }
  const bool emulated =
      d.transport == hw::Transport::kEmulated || d.transport == hw::Transport::kEmulatedGpio;
  if (emulated && s.display == Settings::Display::kNone) {
    throw ParameterError("display",
                         fmt::format("expected offscreen or x11 with transport {} (the emulated "
                                     "chip looks at the stimulus display), found none",
                                     hw::ToString(d.transport)));
  }
  s.emulated_display_lag_s = p.GetDouble("emulator.display_lag_s");
  s.x11.display_name = p.GetString("display_name");
  s.x11.output = p.GetString("display_output");
  s.x11.fullscreen = p.GetBool("display_fullscreen");
  s.x11.vsync = p.GetBool("display_vsync");
  s.cost = sensors::ReadFireflyCostModel(p);
  const std::vector<double>& rect = p.GetDoubleList("display_rect_px");
  if (!rect.empty()) {
    if (rect.size() != 4 || rect[2] < 1 || rect[3] < 1) {
      throw ParameterError("display_rect_px",
                           fmt::format("expected [] or [x, y, width, height] with width and "
                                       "height >= 1, found {} values",
                                       rect.size()));
    }
    for (int i = 0; i < 4; ++i) s.x11.rect_px[i] = static_cast<int>(rect[i]);
  }

  hw::ChipEmulatorConfig& chip = d.emulated_chip;
  const std::string& lut = p.GetString("lut");
  try {
    s.lut = lut.empty() ? sensors::SharedDefaultLut()
                        : std::make_shared<const sensors::IntensityLut>(
                              sensors::IntensityLut::Load(std::filesystem::path(lut)));
  } catch (const std::exception& e) {
    throw ParameterError("lut", e.what());
  }
  chip.lut = s.lut;
  chip.present = p.GetBool("emulator.chip_present");
  chip.chip_seed = static_cast<std::uint64_t>(p.GetInt("emulator.chip_seed"));
  chip.fpn_offset_sigma_codes = p.GetDouble("emulator.fpn_offset_sigma_codes");
  chip.fpn_gain_sigma = p.GetDouble("emulator.fpn_gain_sigma");
  chip.temporal_noise_sigma_codes = p.GetDouble("emulator.temporal_noise_sigma_codes");
  // The rendering fills the read-out region: the paper aligns the display's
  // image with the sensor's active area.
  chip.optics = {d.mode.first_row, d.mode.first_col, d.mode.rows, d.mode.cols};
  const std::vector<double>& offset = p.GetDoubleList("emulator.lens_offset_px");
  if (offset.size() != 2) {
    throw ParameterError("emulator.lens_offset_px",
                         fmt::format("expected [dx, dy], found {} values", offset.size()));
  }
  chip.optics.offset_x_px = offset[0];
  chip.optics.offset_y_px = offset[1];
  chip.optics.scale = p.GetDouble("emulator.lens_scale");
  chip.optics.blur_sigma_px = p.GetDouble("emulator.lens_blur_sigma_px");
  hw::LinkFaults& f = d.emulated_faults;
  f.byte_drop_rate = p.GetDouble("emulator.byte_drop_rate");
  f.bit_flip_rate = p.GetDouble("emulator.bit_flip_rate");
  f.garbage_rate = p.GetDouble("emulator.garbage_rate");
  f.stall_rate = p.GetDouble("emulator.stall_rate");
  f.stall_s = p.GetDouble("emulator.stall_s");
  f.disconnect_after_s = p.GetDouble("emulator.disconnect_after_s");
  f.frame_loss_rate = p.GetDouble("emulator.frame_loss_rate");
  f.clock_step_at_frame = p.GetInt("emulator.clock_step_at_frame");
  f.clock_step_s = p.GetDouble("emulator.clock_step_s");
  f.uniform_from_frame = p.GetInt("emulator.uniform_from_frame");
  f.uniform_frames = p.GetInt("emulator.uniform_frames");
  f.uniform_value = static_cast<int>(p.GetInt("emulator.uniform_value"));
  const auto baud = static_cast<int>(p.GetInt("emulator.baud"));
  f.reported_baud = baud == 0 ? d.baud : baud;
  hw::GpioFaults& g = d.emulated_gpio_faults;
  g.bias_supported = p.GetBool("emulator.gpio_bias_supported");
  g.read_error_every = static_cast<std::uint64_t>(p.GetInt("emulator.gpio_read_error_every"));
  g.seed = chip.chip_seed;
  return s;
}

StimulusParts OpenStimulus(Settings* s) {
  StimulusParts parts;
  switch (s->display) {
    case Settings::Display::kNone:
      break;
    case Settings::Display::kOffscreen: {
      auto offscreen = std::make_unique<hw::OffscreenDisplay>(s->emulated_display_lag_s);
      parts.source = offscreen.get();
      parts.display = std::move(offscreen);
      break;
    }
    case Settings::Display::kX11: {
#if BEELOOP_HAVE_X11_DISPLAY
      std::unique_ptr<hw::X11Display> window;
      try {
        window = std::make_unique<hw::X11Display>(s->x11);
        if (s->device.transport == hw::Transport::kEmulated ||
            s->device.transport == hw::Transport::kEmulatedGpio) {
          parts.screen = std::make_unique<hw::X11ScreenSource>(*window);
          parts.source = parts.screen.get();
        }
      } catch (const hw::HardwareError& e) {
        throw ParameterError("display_name", e.what());
      } catch (const std::invalid_argument& e) {
        throw ParameterError("display_rect_px", e.what());
      }
      parts.display = std::move(window);
#endif  // ReadSettings refuses display: x11 without it
      break;
    }
  }
  s->device.display = parts.source;
  return parts;
}

std::unique_ptr<hardware::FpnMask> LoadConfiguredFpnMask(const Settings& settings) {
  if (settings.fpn_mask.empty()) return nullptr;
  try {
    return std::make_unique<hardware::FpnMask>(
        hardware::LoadFpnMask(settings.fpn_mask, settings.device.mode));
  } catch (const std::exception& e) {
    throw ParameterError("fpn_mask_dir", e.what());
  }
}

}  // namespace beeloop::centeye_firefly
