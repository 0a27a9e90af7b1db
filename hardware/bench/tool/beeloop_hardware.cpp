// beeloop-hardware: bench tools for the centeye_firefly sensor, reached as
// `beeloop hardware ...` (git-style dispatch). Reads a run configuration the
// way a run does (same plugin schema, same --set overrides), opens the device
// and reports on it.
//
//   beeloop hardware probe CONFIG   what answers on the link, the chip probe,
//                                   frame rate and latency at each binning
//   beeloop hardware fpn CONFIG     capture the fixed-pattern mask of the
//                                   configured mode from a uniform field
//   beeloop hardware latency CONFIG (= beeloop calibrate latency) display-to-
//                                   sensor latency: flash a patch, watch for it
//   beeloop validate-sensor CONFIG   (= beeloop hardware validate-sensor) the
//                                   chip against the sensor model on the same
//                                   rendered views: the paper's Fig. 9
//   beeloop calibrate capture CONFIG (= beeloop hardware capture) the chip's
//                                   response to displayed colours, the samples
//                                   of the intensity LUT (paper Fig. 7)

#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <opencv2/video/tracking.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/config.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/simulation.hpp"
#include "beeloop/hardware/fpn_mask.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"
#include "beeloop/sensors/colour_grid.hpp"
#include "beeloop/sensors/firefly_model.hpp"
#include "capture_journal.hpp"
#include "centeye_firefly_settings.hpp"
#include "tool_support.hpp"

namespace {

namespace hw = beeloop::hardware;
namespace fw = beeloop::firmware;
namespace cf = beeloop::centeye_firefly;
using beeloop::cli::kExitBadInput;
using beeloop::cli::kExitFailed;
using beeloop::cli::kExitOk;

/// The sensor settings of a run configuration; bad input for another sensor plugin.
cf::Settings SensorSettings(const beeloop::RunConfig& config) {
  const std::string config_path = config.source.string();
  const beeloop::SlotConfig& sensor = config.slots.at("sensor");
  if (sensor.plugin != "centeye_firefly") {
    throw beeloop::ConfigError(
        fmt::format("{}: expected sensor.plugin: centeye_firefly (a hardware sensor), found '{}'",
                    config_path, sensor.plugin));
  }
  try {
    return cf::ReadSettings(sensor.params);
  } catch (const beeloop::ParameterError& e) {
    throw beeloop::ConfigError(fmt::format("{}: sensor parameter '{}' ({}): {}", config_path,
                                           e.key(), sensor.params.Origin(e.key()), e.what()));
  }
}

/// What the chip looks at during a bench check: a uniform mid-grey field on
/// the configured display (on a bench with display none, whatever its
/// monitor shows).
cf::StimulusParts UniformField(cf::Settings* s) {
  cf::StimulusParts parts = cf::OpenStimulus(s);
  if (parts.display) {
    beeloop::Image grey(s->resolution_px, s->resolution_px, 3);
    std::fill(grey.data(), grey.data() + grey.size_bytes(), 128);
    parts.display->Show(grey);
  }
  return parts;
}

/// The display a bench step flashes or shows views on; bad input for display: none.
hw::StimulusDisplay& RequireDisplay(const cf::StimulusParts& stimulus,
                                    const std::string& config_path, const char* step) {
  if (!stimulus.display) {
    throw beeloop::ConfigError(fmt::format(
        "{}: {} uses the stimulus display: expected sensor.display offscreen or x11, found none",
        config_path, step));
  }
  return *stimulus.display;
}

/// Mean ADC code of a frame.
double MeanCode(const hw::CapturedFrame& frame) {
  double sum = 0;
  for (std::uint8_t p : frame.pixels) sum += p;
  return sum / static_cast<double>(frame.pixels.size());
}

/// A missing device, a refused one, no answer or no chip: the bench is not
/// what the configuration says (exit 2). Anything else failed (exit 1).
int HardwareExitCode(const hw::HardwareError& e) {
  using Kind = hw::HardwareError::Kind;
  switch (e.kind()) {
    case Kind::kNoDevice:
    case Kind::kPermissionDenied:
    case Kind::kNoChip:
    case Kind::kTimeout:
      return kExitBadInput;
    default:
      return kExitFailed;
  }
}

/// A board counter, or "-" where the board does not keep it.
std::string Count(std::uint32_t value) {
  return value == fw::StatusPayload::kUnknown ? std::string("-") : std::to_string(value);
}

void PrintBoardStatus(const fw::StatusPayload& st) {
  std::string clock = fw::ToString(st.clock_source);
  if (st.core_clock_hz != 0) clock += fmt::format(" at {:.0f} MHz", st.core_clock_hz / 1e6);
  if (st.clock_flags & fw::kClockExternalFailed) clock += ", external clock not ready";
  if (st.clock_flags & fw::kClockPllFailed) clock += ", PLL did not lock";
  if (st.clock_flags & fw::kClockSwitchFailed) clock += ", clock switch timed out";
  std::cout << fmt::format("  board clock: {}\n", clock);
  std::cout << fmt::format(
      "  board link: {} overruns, {} line errors, {} bytes dropped in, {} out, {} messages "
      "rejected; ADC timeouts {}\n",
      Count(st.serial_overruns), Count(st.serial_line_errors), Count(st.serial_rx_dropped),
      Count(st.serial_tx_dropped), st.messages_rejected, Count(st.adc_timeouts));
  if (st.stack_size_bytes != fw::StatusPayload::kUnknown) {
    std::cout << fmt::format("  board stack: {} of {} bytes used at most\n",
                             Count(st.stack_used_bytes), st.stack_size_bytes);
  }
}

int Probe(const std::string& config_path, const std::vector<std::string>& overrides, int frames) {
  beeloop::PluginLoader loader;
  cf::Settings s = SensorSettings(beeloop::LoadRunConfig(config_path, overrides, loader));
  const cf::StimulusParts stimulus = UniformField(&s);
  const auto device = hw::FireflyDevice::Open(s.device);
  const hw::DeviceInfo& info = device->info();
  const fw::ChipMode region = s.device.mode;
  std::cout << fmt::format("centeye_firefly over {} link {}\n", info.transport, info.path);
  std::cout << fmt::format("  board: {}, firmware {}\n", info.board, info.firmware_version);
  std::cout << fmt::format(
      "  chip probe: answered (ADC codes moved {:.1f} on average when RESB stepped 63 -> 31)\n",
      static_cast<double>(info.probe_sum_abs_change_codes) / fw::ProbeResult::kProbePixels);
  std::cout << fmt::format("  region: rows {}+{}, cols {}+{} (resolution_px {})\n",
                           region.first_row, region.rows, region.first_col, region.cols,
                           s.resolution_px);
  if (const auto status = device->BoardStatus()) PrintBoardStatus(*status);
  std::cout << "  binning  output   frames/s  latency mean / max (ms)  lost\n";
  for (int b : {1, 2, 4, 8}) {
    fw::ChipMode mode = region;
    mode.bin_rows = mode.bin_cols = static_cast<std::uint8_t>(b);
    device->SetMode(mode);
    hw::CapturedFrame frame;
    (void)device->Capture(&frame, s.frame_timeout_s);  // settle after the mode change
    int got = 0, lost = 0;
    double latency_sum = 0, latency_max = 0;
    const double start = hw::MonotonicSeconds();
    for (int i = 0; i < frames; ++i) {
      if (!device->Capture(&frame, s.frame_timeout_s)) {
        ++lost;
        continue;
      }
      ++got;
      latency_sum += frame.latency_s;
      latency_max = std::max(latency_max, frame.latency_s);
    }
    const double wall = hw::MonotonicSeconds() - start;
    std::cout << fmt::format("  {}x{}      {:>3}x{:<3}  {:>8.1f}  {:>10.3f} / {:<10.3f}  {}\n", b,
                             b, mode.output_cols(), mode.output_rows(), wall > 0 ? got / wall : 0.0,
                             got ? 1e3 * latency_sum / got : 0.0, 1e3 * latency_max, lost);
  }
  device->SetMode(region);
  return kExitOk;
}

int Fpn(const std::string& config_path, const std::vector<std::string>& overrides, int frames,
        std::string out_dir) {
  beeloop::PluginLoader loader;
  cf::Settings s = SensorSettings(beeloop::LoadRunConfig(config_path, overrides, loader));
  if (out_dir.empty()) out_dir = s.fpn_mask.empty() ? "fpn" : s.fpn_mask;
  const cf::StimulusParts stimulus = UniformField(&s);
  const auto device = hw::FireflyDevice::Open(s.device);
  std::cout << fmt::format("capturing {} frames of a uniform field from {} ({})...\n", frames,
                           device->info().path, device->info().board);
  const hw::FpnMask mask = hw::CaptureFpnMask(*device, frames, s.frame_timeout_s);
  const auto path = hw::SaveFpnMask(mask, out_dir);
  const int highest = *std::max_element(mask.offsets.begin(), mask.offsets.end());
  std::cout << fmt::format("wrote {} ({} x {} superpixels, offsets 0..{} codes)\n", path.string(),
                           mask.mode.output_cols(), mask.mode.output_rows(), highest);
  std::cout << fmt::format("use it with --set sensor.fpn_mask_dir={}\n", out_dir);
  return kExitOk;
}

/// Display-to-sensor latency with the sensor as the photodiode: the display
/// turns from black to white, and 8 x 8 superpixels of the region are read as
/// fast as the link allows until their mean crosses halfway; the latency is
/// the time from the frame's presentation to the request of the first frame
/// that saw it (resolution: one capture).
int Latency(const std::string& config_path, const std::vector<std::string>& overrides, int trials) {
  beeloop::PluginLoader loader;
  cf::Settings s = SensorSettings(beeloop::LoadRunConfig(config_path, overrides, loader));
  const cf::StimulusParts stimulus = cf::OpenStimulus(&s);
  hw::StimulusDisplay& display = RequireDisplay(stimulus, config_path, "latency");
  s.device.mode.bin_rows = s.device.mode.bin_cols = 8;  // few superpixels: fast frames
  const auto device = hw::FireflyDevice::Open(s.device);
  beeloop::Image black(s.resolution_px, s.resolution_px, 3), white = black;
  std::fill(white.data(), white.data() + white.size_bytes(), 255);
  hw::CapturedFrame frame;
  auto mean_after = [&](const beeloop::Image& shown, double wait_s) {
    display.Show(shown);
    std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
    return device->Capture(&frame, s.frame_timeout_s) ? MeanCode(frame) : std::nan("");
  };
  const double dark = mean_after(black, 0.5), bright = mean_after(white, 0.5);
  if (!(bright > dark + 4)) {
    throw hw::HardwareError(
        hw::HardwareError::Kind::kNoChip,
        fmt::format("latency: expected the sensor's mean to rise by more than 4 codes from a "
                    "black to a white display, found {:.1f} -> {:.1f}: is it looking at it?",
                    dark, bright));
  }
  const double halfway = 0.5 * (dark + bright);
  std::vector<double> latencies_s;
  for (int trial = 0; trial < trials; ++trial) {
    (void)mean_after(black, 0.1);
    display.Show(white);
    const double shown_s = display.PresentationTime_s();
    for (;;) {
      const double requested_s = hw::MonotonicSeconds();
      if (requested_s - shown_s > 2.0) {
        throw hw::HardwareError(hw::HardwareError::Kind::kTimeout,
                                "latency: the white patch did not reach the sensor within 2 s");
      }
      if (!device->Capture(&frame, s.frame_timeout_s)) continue;
      if (MeanCode(frame) > halfway) {
        latencies_s.push_back(std::max(0.0, requested_s - shown_s));
        break;
      }
    }
  }
  std::sort(latencies_s.begin(), latencies_s.end());
  auto quantile = [&](double q) {
    return latencies_s[static_cast<std::size_t>(q * static_cast<double>(latencies_s.size() - 1))];
  };
  std::cout << fmt::format(
      "display-to-sensor latency over {} flashes (black -> white, {:.1f} -> {:.1f} codes):\n"
      "  min {:.2f} ms, median {:.2f} ms, 95 % {:.2f} ms, max {:.2f} ms\n"
      "suggested: --set run.latency_s={:.4f} (the median)\n",
      trials, dark, bright, 1e3 * latencies_s.front(), 1e3 * quantile(0.5), 1e3 * quantile(0.95),
      1e3 * latencies_s.back(), quantile(0.5));
  return kExitOk;
}

/// Per-pixel statistics of captured - model over one image.
struct DiffStats {
  double mean = 0, sd = 0, mean_abs = 0;
};

/// The affine warp that takes the model image onto the captured one
/// (OpenCV's ECC), as a shift about the image centre and a scale; NaN when
/// it does not converge.
struct Alignment {
  double dx_px = std::nan(""), dy_px = std::nan(""), scale = std::nan("");
};

Alignment FitAlignment(const beeloop::Image& model, const std::vector<std::uint8_t>& captured) {
  cv::Mat m(model.height(), model.width(), CV_8UC1, const_cast<std::uint8_t*>(model.data()));
  cv::Mat c(model.height(), model.width(), CV_8UC1, const_cast<std::uint8_t*>(captured.data()));
  cv::Mat mf, cf32;
  m.convertTo(mf, CV_32F);
  c.convertTo(cf32, CV_32F);
  cv::Mat warp = cv::Mat::eye(2, 3, CV_32F);
  Alignment a;
  try {
    cv::findTransformECC(
        mf, cf32, warp, cv::MOTION_AFFINE,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-7), cv::noArray(),
        5);
  } catch (const cv::Exception&) {
    return a;  // did not converge (a flat image, say)
  }
  // captured(x) = model(A^-1 (x - t)); about the centre c the shift is t + (A - I) c.
  const double a00 = warp.at<float>(0, 0), a01 = warp.at<float>(0, 1);
  const double a10 = warp.at<float>(1, 0), a11 = warp.at<float>(1, 1);
  const double cx = (model.width() - 1) / 2.0, cy = (model.height() - 1) / 2.0;
  a.dx_px = warp.at<float>(0, 2) + (a00 - 1) * cx + a01 * cy;
  a.dy_px = warp.at<float>(1, 2) + a10 * cx + (a11 - 1) * cy;
  a.scale = std::sqrt(std::abs(a00 * a11 - a01 * a10));
  return a;
}

double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

int ValidateSensor(const std::string& config_path, const std::vector<std::string>& overrides,
                   int images, std::uint64_t seed, double settle_s, const std::string& out_dir) {
  namespace fs = std::filesystem;
  beeloop::PluginLoader loader;
  const beeloop::RunConfig config = beeloop::LoadRunConfig(config_path, overrides, loader);
  cf::Settings s = SensorSettings(config);
  const cf::StimulusParts stimulus = cf::OpenStimulus(&s);
  hw::StimulusDisplay& display = RequireDisplay(stimulus, config_path, "validate-sensor");
  auto environment = loader.Create<beeloop::IEnvironment>(config.slots.at("environment").plugin);
  beeloop::ConfigureSlot(*environment, config, "environment");
  beeloop::RunContext context;
  environment->Start(context);
  const auto device = hw::FireflyDevice::Open(s.device);
  // The sensor model of the same configuration, noise off: what virtual_firefly computes.
  beeloop::sensors::FireflyConfig model_config;
  model_config.array_mode = beeloop::sensors::PixelArrayMode::kSquare;
  model_config.square_resolution_px = s.resolution_px;
  model_config.bin_rows = s.device.mode.bin_rows;
  model_config.bin_cols = s.device.mode.bin_cols;
  model_config.field_of_view_deg = s.fov_deg;
  beeloop::sensors::FireflyModel model(s.lut, model_config);
  beeloop::CameraSpec camera;
  camera.width_px = camera.height_px = s.resolution_px;
  camera.fov_deg = s.fov_deg;
  camera.supersample =
      beeloop::ResolveSupersample(s.supersample, camera.width_px, camera.height_px);

  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> x_m(-0.5, 0.5), z_m(0.3, 1.0), psi_rad(-0.2, 0.2);
  std::vector<std::int64_t> histogram(511, 0);  // captured - model, -255 .. 255
  std::string images_csv =
      "image,x_m,z_m,psi_rad,mean_diff,sd_diff,mean_abs_diff,dx_px,dy_px,scale\n";
  std::vector<double> dxs, dys, scales;
  beeloop::Image rgb, expected;
  hw::CapturedFrame frame;
  double sum = 0, sum_sq = 0, sum_abs = 0;
  std::int64_t count = 0;
  for (int i = 0; i < images; ++i) {
    // Drawn in this order (x, z, psi): the views are the same for the same seed as before.
    const double x = x_m(random);
    const double z = z_m(random);
    const double psi = psi_rad(random);
    const beeloop::Pose pose = beeloop::Pose::Planar(x, 0, z, psi);
    environment->Render(camera, pose, &rgb);
    display.Show(rgb);
    if (settle_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(settle_s));
    bool ok = false;
    for (int attempt = 0; attempt < 5 && !ok; ++attempt) {
      ok = device->Capture(&frame, s.frame_timeout_s);
    }
    if (!ok) throw hw::HardwareError(hw::HardwareError::Kind::kTimeout, "no frame in 5 tries");
    model.Process(rgb, &expected);
    if (frame.pixels.size() != expected.size_bytes()) {
      throw beeloop::Error(fmt::format("captured {} x {} superpixels, the model {} x {}",
                                       frame.cols, frame.rows, expected.width(),
                                       expected.height()));
    }
    DiffStats d;
    const std::size_t n = frame.pixels.size();
    for (std::size_t k = 0; k < n; ++k) {
      const int diff = static_cast<int>(frame.pixels[k]) - static_cast<int>(expected.data()[k]);
      ++histogram[diff + 255];
      d.mean += diff;
      d.sd += static_cast<double>(diff) * diff;
      d.mean_abs += std::abs(diff);
    }
    sum += d.mean;
    sum_sq += d.sd;
    sum_abs += d.mean_abs;
    count += static_cast<std::int64_t>(n);
    d.mean /= n;
    d.sd = std::sqrt(std::max(0.0, d.sd / n - d.mean * d.mean));
    d.mean_abs /= n;
    const Alignment a = FitAlignment(expected, frame.pixels);
    dxs.push_back(a.dx_px);
    dys.push_back(a.dy_px);
    scales.push_back(a.scale);
    images_csv += fmt::format("{},{},{},{},{},{},{},{},{},{}\n", i, x, z, psi, d.mean, d.sd,
                              d.mean_abs, a.dx_px, a.dy_px, a.scale);
    std::cerr << fmt::format("\r  image {}/{}", i + 1, images) << std::flush;
  }
  std::cerr << "\n";
  environment->Stop();
  const double mean = sum / count;
  const double sd = std::sqrt(std::max(0.0, sum_sq / count - mean * mean));
  const Alignment median{Median(dxs), Median(dys), Median(scales)};

  fs::create_directories(out_dir);
  std::string hist_csv = "difference_codes,count\n";
  for (int k = 0; k < 511; ++k) hist_csv += fmt::format("{},{}\n", k - 255, histogram[k]);
  beeloop::WriteFileAtomically(fs::path(out_dir) / "histogram.csv", hist_csv);
  beeloop::WriteFileAtomically(fs::path(out_dir) / "images.csv", images_csv);
  const std::string summary = fmt::format(
      "{{\n  \"config\": \"{}\",\n  \"device\": \"{}\",\n  \"board\": \"{}\",\n"
      "  \"images\": {},\n  \"pixels\": {},\n  \"mean_diff_codes\": {},\n"
      "  \"sd_diff_codes\": {},\n  \"mean_abs_diff_codes\": {},\n"
      "  \"alignment_median\": {{\"dx_px\": {}, \"dy_px\": {}, \"scale\": {}}}\n}}\n",
      config_path, device->info().path, device->info().board, images, count, mean, sd,
      sum_abs / count, median.dx_px, median.dy_px, median.scale);
  beeloop::WriteFileAtomically(fs::path(out_dir) / "summary.json", summary);
  std::cout << fmt::format(
      "{} views: captured - model over {} pixels: mean {:.3f}, sd {:.3f}, mean |d| {:.3f} codes\n"
      "fitted alignment (median): shift {:.2f}, {:.2f} px, scale {:.4f}\n",
      images, count, mean, sd, sum_abs / count, median.dx_px, median.dy_px, median.scale);
  std::string why;
  if (!beeloop::cli::RunPythonScript("beeloop_fig9.py", {out_dir}, &why)) {
    std::cerr << "beeloop validate-sensor: figure not drawn: " << why << "\n";
    return kExitFailed;
  }
  std::cout << fmt::format("written to {} (fig9.png, histogram.csv, images.csv, summary.json)\n",
                           out_dir);
  return kExitOk;
}

/// How `beeloop calibrate capture` measures and when it stops.
struct CaptureOptions {
  std::string output = "samples.csv";
  int frames = 4;
  double settle_s = 0.05;
  double max_span_codes = 1.0;
  std::size_t max_colours = 20000;
  int initial_step = 32;
};

/// The chip mode as the LUT header records it.
std::string DescribeMode(const fw::ChipMode& m) {
  return fmt::format("bin {}x{}, rows {}+{}, cols {}+{}", m.bin_rows, m.bin_cols, m.first_row,
                     m.rows, m.first_col, m.cols);
}

/// The capture's start as ISO 8601 UTC: now, or $SOURCE_DATE_EPOCH when set
/// (the reproducible-builds convention), so that a scripted capture can be
/// made byte-identical.
std::string CaptureTimeUtc() {
  std::int64_t now = static_cast<std::int64_t>(std::time(nullptr));
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH"); epoch != nullptr && *epoch != '\0') {
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(epoch, &end, 10);
    constexpr long long kLastSecondOf9999 = 253402300799;  // what ParseUtc reads back
    if (*end != '\0' || errno != 0 || v < 0 || v > kLastSecondOf9999) {
      throw beeloop::ConfigError(fmt::format(
          "SOURCE_DATE_EPOCH: expected seconds since 1970 up to the year 9999, found '{}'", epoch));
    }
    now = v;
  }
  return beeloop::sensors::FormatUtc(now);
}

/// "1h02m", "3m05s", "12s".
std::string Duration(double s) {
  const auto total = static_cast<long long>(std::max(0.0, s) + 0.5);
  if (total >= 3600) return fmt::format("{}h{:02}m", total / 3600, total / 60 % 60);
  if (total >= 60) return fmt::format("{}m{:02}s", total / 60, total % 60);
  return fmt::format("{}s", total);
}

/// Shows each colour of an adaptive grid full-field, waits for the display
/// to settle, averages the chip's response over its region and `frames`
/// frames, and refines the grid until neighbouring colours (the corners of
/// every grid cell) differ by less than max_span_codes: the paper's rule for
/// its ~17,000-colour calibration (Section II-B-2). Every measurement goes to
/// OUTPUT.partial as it is made, so a killed capture resumes where it stopped.
int Capture(const std::string& config_path, const std::vector<std::string>& overrides,
            const CaptureOptions& o) {
  beeloop::PluginLoader loader;
  cf::Settings s = SensorSettings(beeloop::LoadRunConfig(config_path, overrides, loader));
  beeloop::sensors::AdaptiveColourGrid::Options grid_options;
  grid_options.initial_levels.clear();
  for (int v = 0; v < 255; v += o.initial_step) {
    grid_options.initial_levels.push_back(static_cast<std::uint8_t>(v));
  }
  grid_options.initial_levels.push_back(255);
  grid_options.max_cell_span_codes = o.max_span_codes;
  grid_options.max_colours = o.max_colours;
  beeloop::sensors::AdaptiveColourGrid grid = [&] {
    try {
      return beeloop::sensors::AdaptiveColourGrid(grid_options);
    } catch (const std::invalid_argument& e) {
      throw beeloop::ConfigError(fmt::format("--max-colours / --initial-step: {}", e.what()));
    }
  }();
  const std::unique_ptr<hw::FpnMask> fpn = cf::LoadConfiguredFpnMask(s);
  // What must match for a capture to be resumed: how each colour is
  // measured and when refinement stops (not the device path: a pty moves).
  beeloop::sensors::CalibrationMetadata settings;
  settings.Add("sensor_mode", DescribeMode(s.device.mode));
  settings.Add("fpn_mask", fpn ? hw::FpnMaskFileName(fpn->mode) : "none");
  settings.Add("frames", std::to_string(o.frames));
  settings.Add("settle_s", fmt::format("{}", o.settle_s));
  settings.Add("rule", fmt::format("cell span < {} codes", o.max_span_codes));
  settings.Add("max_colours", std::to_string(o.max_colours));
  settings.Add("initial_step", std::to_string(o.initial_step));
  // The display and the device first: a bench that is not there is found
  // before any file is written.
  const cf::StimulusParts stimulus = cf::OpenStimulus(&s);
  hw::StimulusDisplay& display = RequireDisplay(stimulus, config_path, "capture");
  const auto device = hw::FireflyDevice::Open(s.device);
  const std::filesystem::path journal_path = o.output + ".partial";
  cf::CaptureJournal journal(journal_path, settings, CaptureTimeUtc());
  for (const auto& sample : journal.resumed()) {
    grid.Record({sample.r, sample.g, sample.b}, sample.response_codes);
  }
  if (!journal.resumed().empty()) {
    std::cerr << fmt::format("resuming {}: {} colours measured since {}\n", journal_path.string(),
                             journal.resumed().size(), journal.captured_utc());
  }

  std::cerr << fmt::format("capturing the response of {} ({}, {}) to displayed colours\n",
                           device->info().path, device->info().board, DescribeMode(s.device.mode));
  beeloop::Image field(s.resolution_px, s.resolution_px, 3);
  hw::CapturedFrame frame;
  const auto measure = [&](const beeloop::sensors::Colour& c) {
    for (std::size_t i = 0; i < field.size_bytes(); i += 3) {
      field.data()[i] = c.r;
      field.data()[i + 1] = c.g;
      field.data()[i + 2] = c.b;
    }
    display.Show(field);
    if (o.settle_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(o.settle_s));
    double sum = 0;
    std::size_t pixels = 0;
    for (int got = 0, lost = 0; got < o.frames;) {
      if (!device->Capture(&frame, s.frame_timeout_s)) {
        if (++lost > s.max_consecutive_losses) {
          throw hw::HardwareError(hw::HardwareError::Kind::kTimeout,
                                  fmt::format("capture: {} frames lost in a row", lost));
        }
        continue;
      }
      lost = 0;
      ++got;
      if (fpn) hw::ApplyFpnMask(*fpn, frame.pixels.data());
      for (std::uint8_t p : frame.pixels) sum += p;
      pixels += frame.pixels.size();
    }
    return sum / static_cast<double>(pixels);
  };

  const bool tty = ::isatty(STDERR_FILENO) != 0;
  int round = 0;
  std::size_t measured_now = 0;
  const double start_s = hw::MonotonicSeconds();
  do {
    ++round;
    const std::vector<beeloop::sensors::Colour> pending = grid.Pending();
    const auto status = grid.status();
    double last_report_s = 0;
    int last_decile = -1;
    for (std::size_t i = 0; i < pending.size(); ++i) {
      const double response = measure(pending[i]);
      grid.Record(pending[i], response);
      journal.Append(pending[i], response);
      ++measured_now;
      const double now_s = hw::MonotonicSeconds();
      const double fraction = static_cast<double>(i + 1) / static_cast<double>(pending.size());
      const int decile = static_cast<int>(10 * fraction);
      if ((tty && now_s - last_report_s > 0.2) || (!tty && decile != last_decile) ||
          i + 1 == pending.size()) {
        last_report_s = now_s;
        last_decile = decile;
        const double per_colour_s = (now_s - start_s) / static_cast<double>(measured_now);
        const auto filled = static_cast<std::size_t>(20 * fraction);
        std::cerr << fmt::format(
            "{}round {} (grid {}x{}x{} = {} colours): {}/{} new [{}{}] {:3.0f} %  ETA {}{}",
            tty ? "\r" : "", round, status.levels[0], status.levels[1], status.levels[2],
            status.colours, i + 1, pending.size(), std::string(filled, '#'),
            std::string(20 - filled, '.'), 100 * fraction,
            Duration(per_colour_s * static_cast<double>(pending.size() - i - 1)),
            tty ? "  " : "\n");
      }
    }
    if (tty && !pending.empty()) std::cerr << "\n";
  } while (grid.Refine());

  const auto status = grid.status();
  const std::vector<beeloop::sensors::CalibrationSample> samples = grid.Samples();
  beeloop::sensors::CalibrationMetadata metadata;
  metadata.Add("captured_utc", journal.captured_utc());
  for (const auto& [key, value] : settings.entries) metadata.Add(key, value);
  metadata.Add("device", fmt::format("{} over {}", device->info().board, device->info().transport));
  const std::string verdict =
      status.rule_met
          ? fmt::format("met: every cell spans < {} codes (largest {:.3f})", o.max_span_codes,
                        status.worst_span_codes)
          : fmt::format(
                "NOT met: a cell at ({}, {}, {}) spans {:.3f} codes ({})", status.worst_cell.r,
                status.worst_cell.g, status.worst_cell.b, status.worst_span_codes,
                status.unsplittable ? "between adjacent codes" : "the colour budget is spent");
  metadata.Add("rule_result", verdict);
  metadata.Add("grid", fmt::format("{} x {} x {} levels", status.levels[0], status.levels[1],
                                   status.levels[2]));
  std::ostringstream csv;
  beeloop::sensors::WriteCalibrationCsv(csv, samples, metadata);
  beeloop::WriteFileAtomically(o.output, csv.str());
  journal.Remove();
  std::cout << fmt::format(
      "{} colours ({} x {} x {} levels) -> {}\n  rule {}\n"
      "next: beeloop calibrate build-lut {} -o firefly.lut && beeloop calibrate plot-lut "
      "firefly.lut -o fig7.png\n",
      samples.size(), status.levels[0], status.levels[1], status.levels[2], o.output, verdict,
      o.output);
  if (!status.rule_met) {
    std::cerr << "warning: the nearest-neighbour LUT may be off by up to the largest cell span; "
                 "raise --max-colours (or lower the chip's gain) to meet the rule\n";
  }
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  beeloop::cli::DefaultToOneRenderThread();  // before the environment plugin starts EGL
  CLI::App app{"beeloop hardware: bench tools for the centeye_firefly sensor"};
  beeloop::cli::NameTool(app, "beeloop hardware");
  app.require_subcommand(1);
  std::string config_path, out_dir;
  std::vector<std::string> overrides;
  int frames = 50;
  auto* probe = app.add_subcommand(
      "probe", "What answers on the link: board, firmware, chip probe, frame rate per binning");
  probe->add_option("config", config_path, "Run configuration with sensor.plugin centeye_firefly")
      ->required();
  probe->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  probe->add_option("--frames", frames, "Frames timed at each binning")
      ->check(CLI::Range(1, 100000));
  auto* fpn = app.add_subcommand(
      "fpn",
      "Capture the fixed-pattern mask of the configured mode (the chip must see a "
      "uniform field)");
  fpn->add_option("config", config_path, "Run configuration with sensor.plugin centeye_firefly")
      ->required();
  fpn->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  fpn->add_option("--frames", frames, "Frames averaged (Centeye's firmware uses 128)")
      ->check(CLI::Range(1, 100000));
  fpn->add_option("-o,--output", out_dir, "Folder for the mask (default: sensor.fpn_mask_dir)");
  int trials = 20;
  auto* latency = app.add_subcommand(
      "latency", "Display-to-sensor latency: flash the display, sample a small binned region");
  latency->add_option("config", config_path, "Run configuration with sensor.plugin centeye_firefly")
      ->required();
  latency->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  latency->add_option("--trials", trials, "Flashes to time")->check(CLI::Range(1, 10000));
  auto* validate = app.add_subcommand(
      "validate-sensor",
      "Show rendered views, capture each with the chip and run the sensor model on the same "
      "image: per-pixel difference histogram (Fig. 9) and the fitted alignment");
  validate
      ->add_option("config", config_path, "Run configuration with sensor.plugin centeye_firefly")
      ->required();
  validate->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  int images = 20;
  std::uint64_t seed = 1;
  double settle_s = 0;
  std::string validate_dir = "validate_sensor";
  validate->add_option("--images", images, "Views to render, show and capture")
      ->check(CLI::Range(1, 100000));
  validate->add_option("--seed", seed, "Seed of the random poses");
  validate
      ->add_option("--settle-s", settle_s,
                   "Wait after showing a view before capturing it (an LCD's response)")
      ->check(CLI::Range(0.0, 10.0));
  validate->add_option("-o,--output", validate_dir, "Folder for fig9.png and its data");
  CaptureOptions capture_options;
  auto* capture = app.add_subcommand(
      "capture",
      "Show colours full-field, record the chip's mean response to each, refining the colour "
      "steps until neighbouring responses differ by less than 1 code (the LUT's samples, Fig. 7)");
  capture->add_option("config", config_path, "Run configuration with sensor.plugin centeye_firefly")
      ->required();
  capture->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  capture->add_option("-o,--output", capture_options.output,
                      "Samples CSV to write (build-lut's input); OUTPUT.partial holds the capture "
                      "while it runs and resumes it");
  capture->add_option("--frames", capture_options.frames, "Frames averaged per colour")
      ->check(CLI::Range(1, 1000));
  capture
      ->add_option("--settle-s", capture_options.settle_s,
                   "Wait after showing a colour before reading it (an LCD's response; see "
                   "`beeloop calibrate latency`)")
      ->check(CLI::Range(0.0, 10.0));
  capture
      ->add_option("--max-span-codes", capture_options.max_span_codes,
                   "The rule: the corners of every colour-grid cell within less than this (ADC "
                   "codes; the paper's is 1)")
      ->check(CLI::Range(0.01, 255.0));
  capture
      ->add_option("--max-colours", capture_options.max_colours,
                   "Colour budget; the paper's capture showed about 17,000")
      ->check(CLI::Range(8, 16777216));
  capture
      ->add_option("--initial-step", capture_options.initial_step,
                   "Step of the first grid, 8-bit codes (levels 0, step, 2 step, ..., 255)")
      ->check(CLI::Range(1, 255));
  CLI11_PARSE(app, argc, argv);

  return beeloop::cli::RunWithExitCodes([&]() -> int {
    try {
      if (probe->parsed()) return Probe(config_path, overrides, frames);
      if (latency->parsed()) return Latency(config_path, overrides, trials);
      if (capture->parsed()) return Capture(config_path, overrides, capture_options);
      if (validate->parsed()) {
        return ValidateSensor(config_path, overrides, images, seed, settle_s, validate_dir);
      }
      return Fpn(config_path, overrides, fpn->count("--frames") ? frames : 128, out_dir);
    } catch (const hw::HardwareError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return HardwareExitCode(e);
    }
  });
}
