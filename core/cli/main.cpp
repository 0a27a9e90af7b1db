// beeloop: command-line front end.
//
// Exit codes: 0 success, 1 a run or tool failed, 2 bad input (configuration,
// arguments, plugin not found). Subcommands this binary does not know are
// looked up as `beeloop-<name>` next to it (git-style), so domain parts ship
// their own tools (e.g. `beeloop calibrate` is sensors' beeloop-calibrate).

#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "beeloop/core/atomic_file.hpp"
#include "beeloop/core/config.hpp"
#include "beeloop/core/flow.hpp"
#include "beeloop/core/image_header.hpp"
#include "beeloop/core/plugin_loader.hpp"
#include "beeloop/core/recording.hpp"
#include "beeloop/core/regular_file.hpp"
#include "beeloop/core/replay.hpp"
#include "beeloop/core/run_folder.hpp"
#include "beeloop/core/sensor.hpp"
#include "beeloop/core/simulation.hpp"
#include "beeloop/core/version.hpp"
#include "compare.hpp"
#include "image_io.hpp"
#include "plugin_scaffold.hpp"
#include "tool_support.hpp"

namespace fs = std::filesystem;
using beeloop::PluginLoader;

namespace {

using beeloop::cli::kExitBadInput;
using beeloop::cli::kExitFailed;
using beeloop::cli::kExitOk;
using beeloop::cli::SelfDirectory;

/// `beeloop replay`: flow (and controller) on a run's recorded frames.
int ReplayCommand(const std::string& run_dir, const std::vector<std::string>& overrides,
                  bool controller, const std::string& output_dir, const std::string& sensor) {
  PluginLoader loader;
  beeloop::ReplayOptions options;
  options.run_dir = run_dir;
  options.sensor = sensor;
  options.overrides = overrides;
  options.controller = controller;
  options.output_dir = output_dir;
  const beeloop::ReplayResult r = beeloop::Replay(options, loader);
  std::cout << fmt::format(
      "replayed {} on {} ticks ({} fresh frames) of {}\n"
      "  flow step {:.1f} us mean; largest difference from the recorded flow {:.6g} px/s\n",
      r.flow_plugin, r.loop_frames, r.fresh_frames, run_dir, 1e6 * r.flow_step_mean_s,
      r.max_flow_difference_px_per_s);
  if (controller) {
    std::cout << fmt::format("  largest command difference: thrust {:.6g} N, torque {:.6g} N m\n",
                             r.max_thrust_difference_N, r.max_torque_difference_Nm);
  }
  std::cout << fmt::format("  written to {}\n", r.output_dir.string());
  return kExitOk;
}

/// Redraw plot.png of a run folder with the bundled matplotlib script.
int Plot(const fs::path& run_dir) {
  std::string why;
  int script_status = 0;
  if (!beeloop::cli::RunPythonScript("beeloop_plot.py", {run_dir.string()}, &why, &script_status)) {
    std::cerr << "beeloop plot: " << why << "\n";
    return script_status == kExitBadInput ? kExitBadInput : kExitFailed;
  }
  return kExitOk;
}

int RunCommand(const std::string& config_path, const std::vector<std::string>& overrides,
               const std::string& output_dir, bool quiet) {
  // SIGINT, SIGTERM, SIGHUP end the run at the next tick with everything so
  // far written (status "interrupted", exit 128 + signal); a second one kills.
  beeloop::InstallInterruptHandlers();
  PluginLoader loader;
  beeloop::RunConfig config = beeloop::LoadRunConfig(config_path, overrides, loader);
  if (!output_dir.empty()) {
    // Set directly, not through --set: a folder name is not YAML.
    config.run.Set("output_dir", output_dir);
    config.run.SetOrigin("output_dir", "-o");
  }
  beeloop::Simulation simulation(std::move(config), loader);
  const std::string mode = simulation.config().run.GetString("progress");
  // On a terminal: one line redrawn in place. Off one (a log, CI), a real-time
  // run prints a line at every 10 %, so a two-minute bench run shows its health.
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const bool in_place = mode == "on" || (mode == "auto" && tty);
  const bool every_tenth = !in_place && mode == "auto" && simulation.real_time() && !quiet;
  const bool show = in_place || every_tenth;
  const auto wall_start = std::chrono::steady_clock::now();
  beeloop::Simulation::Progress progress;
  if (show) {
    progress = [wall_start, in_place,
                next_tenth = 1](const beeloop::Simulation::ProgressReport& r) mutable {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
      if (in_place && elapsed < 2.0) return;  // short runs stay quiet
      if (!in_place && r.fraction * 10 < next_tenth) return;
      const std::string health =
          r.hardware ? fmt::format(
                           "  lost {} (link errors {}, late ticks {}, catch-up {}, clock "
                           "steps {})",
                           r.frames_lost, r.sensor.link_errors, r.late_ticks,
                           r.sensor.catch_up_frames, r.sensor.clock_steps)
                     : std::string();
      const std::string line = fmt::format("  {:5.1f}%  elapsed {:6.1f} s  ETA {:6.1f} s{}",
                                           100 * r.fraction, elapsed, r.eta_s, health);
      if (in_place) {
        std::fprintf(stderr, "\r%s ", line.c_str());
      } else {
        std::fprintf(stderr, "%s\n", line.c_str());
        next_tenth = static_cast<int>(r.fraction * 10) + 1;
      }
      std::fflush(stderr);
    };
  }
  if (!quiet) {
    std::cout << fmt::format("beeloop {}: {} ({} clock)\n", beeloop::kVersionString, config_path,
                             simulation.real_time() ? "real-time" : "virtual");
  }
  beeloop::RunResult result = simulation.Run(progress);
  if (in_place) std::fprintf(stderr, "\r%100s\r", "");
  const auto& m = result.metrics;
  if (!quiet) {
    std::cout << fmt::format(
        "  status: {}{}\n  virtual time {:.2f} s in {:.2f} s wall: real-time factor {:.1f}\n"
        "  max |{}'|: {:.4f} m/s true, {:.4f} m/s estimated\n"
        "  convergence (<{} m/s for {} s): {} true, {} estimated\n  written to {}\n",
        m.status, m.status_message.empty() ? "" : " (" + m.status_message + ")",
        result.virtual_time_s, result.wall_time_s, result.real_time_factor,
        simulation.config().run.GetString("metrics_axis") == "x" ? "X" : "Z",
        m.max_abs_velocity_mps, m.max_abs_velocity_estimate_mps,
        simulation.config().run.GetDouble("convergence_threshold_mps"),
        simulation.config().run.GetDouble("convergence_hold_s"),
        std::isnan(m.convergence_time_s) ? "never" : fmt::format("{:.2f} s", m.convergence_time_s),
        std::isnan(m.convergence_time_estimate_s)
            ? "never"
            : fmt::format("{:.2f} s", m.convergence_time_estimate_s),
        result.output_dir.string());
    if (simulation.hardware()) {
      std::cout << fmt::format(
          "  hardware: {} frames lost (timeout {}, corrupt {}, geometry {}, binning {}, version "
          "{}, read error {}), {} blind; {} link errors, {} sequence gaps, {} duplicates, {} "
          "reordered, {} stale; {} late ticks, {} catch-up frames, {} interval fallbacks, {} "
          "clock steps\n",
          m.frames_lost, m.frames_lost_by_kind[int(beeloop::FrameLoss::kTimeout)],
          m.frames_lost_by_kind[int(beeloop::FrameLoss::kCorrupt)],
          m.frames_lost_by_kind[int(beeloop::FrameLoss::kGeometry)],
          m.frames_lost_by_kind[int(beeloop::FrameLoss::kBinning)],
          m.frames_lost_by_kind[int(beeloop::FrameLoss::kVersion)],
          m.frames_lost_by_kind[int(beeloop::FrameLoss::kReadError)], m.frames_blind,
          m.sensor_health.link_errors, m.sensor_health.sequence_gaps, m.sensor_health.duplicates,
          m.sensor_health.reordered, m.sensor_health.stale_frames, m.late_ticks,
          m.sensor_health.catch_up_frames, m.sensor_health.interval_fallbacks,
          m.sensor_health.clock_steps);
    }
  }
  if (quiet && m.status != "completed") {
    std::cerr << fmt::format("beeloop run {}: {} ({}), written to {}\n", config_path, m.status,
                             m.status_message, result.output_dir.string());
  }
  // An interrupted run is written but not plotted: whoever pressed Ctrl-C wants out.
  if (simulation.config().run.GetBool("plot") && result.interrupt_signal == 0) {
    if (Plot(result.output_dir) != kExitOk) std::cerr << "  (plot skipped)\n";
  }
  if (result.interrupt_signal != 0) return beeloop::InterruptExitCode(result.interrupt_signal);
  return m.status == "completed" ? kExitOk : kExitFailed;
}

int PluginsCommand(const std::string& describe, bool reference, const std::string& reference_out) {
  PluginLoader loader;
  if (!describe.empty()) {
    std::cout << beeloop::DescribeClass(loader.FindAnySlot(describe));
    return kExitOk;
  }
  if (reference || !reference_out.empty()) {
    const std::string md = beeloop::ConfigurationReferenceMarkdown(loader);
    if (reference_out.empty()) {
      std::cout << md;
    } else {
      beeloop::WriteFileAtomically(reference_out, md);
    }
    return kExitOk;
  }
  // Two classes of one name in one slot: the first in search order is used.
  std::map<std::string, const beeloop::ClassInfo*> first;
  std::map<std::string, int> count;
  for (const auto& c : loader.Classes()) {
    const std::string key = c.slot + "/" + c.name;
    first.emplace(key, &c);
    ++count[key];
  }
  for (const auto& slot : beeloop::SlotNames()) {
    std::cout << slot << ":\n";
    for (const auto& c : loader.Classes()) {
      if (c.slot != slot) continue;
      const std::string key = c.slot + "/" + c.name;
      std::string mark;
      if (count[key] > 1) {
        mark = first[key] == &c
                   ? fmt::format(" [used: first in the search path, {}]", c.library_path.string())
                   : fmt::format(" [shadowed by {}, earlier in the search path; this one: {}]",
                                 first[key]->library_path.string(), c.library_path.string());
      }
      std::cout << fmt::format("  {:<24} {}{}{}\n", c.name, c.summary,
                               c.requires_real_time ? " [hardware]" : "", mark);
    }
  }
  std::cout << "searched:\n";
  for (const auto& dir : loader.search_path()) std::cout << "  " << dir.string() << "\n";
  for (const auto& e : loader.ScanErrors()) std::cout << "skipped: " << e << "\n";
  return kExitOk;
}

beeloop::Image ReadGrey(const std::string& path) {
  // The header first: a decompression bomb is refused before it is decoded.
  const beeloop::ImageHeader header = beeloop::CheckImageFile(path);  // ImageError: exit 2
  cv::Mat m = beeloop::image_io::ReadFile(path, beeloop::image_io::Decode::kGrey8);
  if (m.empty()) throw beeloop::ConfigError(fmt::format("{}: cannot read as an image", path));
  beeloop::CheckDecodedSize(header, m.cols, m.rows, path);
  beeloop::Image image(m.cols, m.rows, 1);
  for (int y = 0; y < m.rows; ++y) {
    std::copy(m.ptr<std::uint8_t>(y), m.ptr<std::uint8_t>(y) + m.cols, image.data() + y * m.cols);
  }
  return image;
}

/// Encode a BGR or grey matrix as PNG and write it atomically.
void WriteEncodedPng(const fs::path& path, const cv::Mat& bgr_or_grey) {
  const std::vector<std::uint8_t> bytes = beeloop::image_io::EncodePng(bgr_or_grey);
  beeloop::WriteFileAtomically(
      path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void WritePng(const fs::path& path, const beeloop::Image& image) {
  cv::Mat m(image.height(), image.width(), image.channels() == 3 ? CV_8UC3 : CV_8UC1,
            const_cast<std::uint8_t*>(image.data()));
  cv::Mat out;
  if (image.channels() == 3) {
    cv::cvtColor(m, out, cv::COLOR_RGB2BGR);
  } else {
    out = m;
  }
  WriteEncodedPng(path, out);
}

/// Colour picture of a dense field: hue = direction, brightness = speed
/// (full brightness at the largest speed in the field); invalid pixels black.
void WriteDensePng(const fs::path& path, const beeloop::DenseFlowField& f) {
  float max_speed = 1e-9f;
  for (std::size_t i = 0; i < f.u_px_per_s.size(); ++i) {
    if (f.valid[i]) max_speed = std::max(max_speed, std::hypot(f.u_px_per_s[i], f.v_px_per_s[i]));
  }
  cv::Mat hsv(f.height, f.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * f.width + x;
      if (!f.valid[i]) continue;
      const double angle = std::atan2(f.v_px_per_s[i], f.u_px_per_s[i]);  // image axes, v down
      const double hue = (angle < 0 ? angle + 2 * M_PI : angle) / (2 * M_PI) * 180.0;
      const double value = 255.0 * std::hypot(f.u_px_per_s[i], f.v_px_per_s[i]) / max_speed;
      hsv.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<std::uint8_t>(hue), 255, static_cast<std::uint8_t>(value));
    }
  }
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  WriteEncodedPng(path, bgr);
}

int FlowCommand(const std::string& a, const std::string& b, const std::string& algorithm,
                std::vector<std::string> params, double rate_hz, const std::string& dense_out) {
  PluginLoader loader;
  const beeloop::ClassInfo& info = loader.Find("flow", algorithm);
  if (!dense_out.empty()) {
    if (info.FindParam("dense_field") == nullptr) {
      throw beeloop::ConfigError(fmt::format(
          "--dense: flow plugin '{}' has no dense field (try lucas_kanade)", algorithm));
    }
    params.push_back("dense_field=true");
  }
  const beeloop::ParameterSet set = beeloop::ValidateKeyValueParameters(params, "--param", info);
  auto flow = loader.Create<beeloop::IFlow>(algorithm);
  flow->Configure(set);
  beeloop::RunContext ctx;
  ctx.loop_period_s = 1.0 / rate_hz;
  flow->Start(ctx);
  // Both headers before either image is decoded: a size mismatch costs nothing.
  const beeloop::ImageHeader ha = beeloop::CheckImageFile(a), hb = beeloop::CheckImageFile(b);
  if (ha.width != hb.width || ha.height != hb.height) {
    throw beeloop::ConfigError(fmt::format("{} is {}x{} but {} is {}x{}: expected the same size", a,
                                           ha.width, ha.height, b, hb.width, hb.height));
  }
  beeloop::SensorFrame fa{0, ReadGrey(a)}, fb{ctx.loop_period_s, ReadGrey(b)};
  beeloop::FlowEstimate f;
  try {
    (void)flow->Step(fa);
    f = flow->Step(fb);
  } catch (const beeloop::Error&) {
    throw;
  } catch (const std::exception& e) {
    // The images are this command's only input: an image the algorithm
    // cannot use (too small, too thin for its window or pyramid) is bad input.
    throw beeloop::ConfigError(
        fmt::format("{} and {} ({}x{} px): flow plugin '{}' cannot use "
                    "them: {}",
                    a, b, ha.width, ha.height, algorithm, e.what()));
  }
  std::cout << fmt::format(
      "{}: mean flow {:+.4f}, {:+.4f} px/frame ({:+.3f}, {:+.3f} px/s at {} Hz), confidence "
      "{:.3f}, "
      "{} valid px\n",
      algorithm, f.flow_x_px_per_s / rate_hz, f.flow_y_px_per_s / rate_hz, f.flow_x_px_per_s,
      f.flow_y_px_per_s, rate_hz, f.confidence, f.valid_pixels);
  if (!dense_out.empty()) {
    const beeloop::DenseFlowField* field = flow->DenseField();
    if (field == nullptr)
      throw beeloop::Error(fmt::format("{} returned no dense field", algorithm));
    WriteDensePng(dense_out, *field);
    std::cout << fmt::format("dense field written to {} (hue: direction, brightness: speed)\n",
                             dense_out);
  }
  return kExitOk;
}

/// `--pose`: X,Z,PSI (m, m, rad; the planar pose, Y = 0) or X,Y,Z,ROLL,PITCH,YAW (m, m, m,
/// deg, deg, deg: the body turned from its hover attitude about its own axes x_b, y_b, z_b;
/// yaw is psi). docs/environment.md, "beeloop render".
beeloop::Pose ParsePose(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (...) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(value)) {
      throw beeloop::ConfigError(fmt::format(
          "--pose '{}': expected X,Z,PSI (m, m, rad) or X,Y,Z,ROLL,PITCH,YAW (m, deg) as finite "
          "numbers, found '{}'",
          text, item));
    }
    v.push_back(value);
  }
  if (v.size() == 3) return beeloop::Pose::Planar(v[0], 0, v[1], v[2]);
  if (v.size() == 6) {
    constexpr double kRadPerDeg = 3.14159265358979323846 / 180;
    return {
        {v[0], v[1], v[2]},
        beeloop::kHoverOrientation * beeloop::Quaternion::FromRollPitchYaw(
                                         v[3] * kRadPerDeg, v[4] * kRadPerDeg, v[5] * kRadPerDeg)};
  }
  throw beeloop::ConfigError(
      fmt::format("--pose '{}': expected X,Z,PSI (3 numbers) or X,Y,Z,ROLL,PITCH,YAW (6), found {}",
                  text, v.size()));
}

int RenderCommand(const std::string& config_path, const std::vector<std::string>& poses,
                  const std::string& out_dir, const std::vector<std::string>& overrides) {
  std::vector<beeloop::Pose> parsed;
  for (const auto& text : poses) parsed.push_back(ParsePose(text));  // all checked before any work
  PluginLoader loader;
  beeloop::RunConfig config = beeloop::LoadRunConfig(config_path, overrides, loader);
  auto env =
      loader.Create<beeloop::IEnvironment>(config.slots.at(beeloop::IEnvironment::kSlot).plugin);
  auto sensor = loader.Create<beeloop::ISensor>(config.slots.at("sensor").plugin);
  beeloop::ConfigureSlot(*env, config, beeloop::IEnvironment::kSlot);
  beeloop::ConfigureSlot(*sensor, config, "sensor");
  beeloop::RunContext ctx;
  ctx.loop_period_s = 1.0 / config.run.GetDouble("loop_rate_hz");
  ctx.plant_step_s = 1.0 / config.run.GetDouble("plant_rate_hz");
  std::vector<std::string> texts = poses;
  if (parsed.empty()) {
    // No --pose: where the run starts, the plant's configured initial pose.
    auto plant = loader.Create<beeloop::IPlant>(config.slots.at("plant").plugin);
    beeloop::ConfigureSlot(*plant, config, "plant");
    plant->Start(ctx);
    const beeloop::Pose start = beeloop::ISensor::Mounted(plant->SensorPose(), sensor->Mount());
    plant->Stop();
    parsed.push_back(start);
    constexpr double kDegPerRad = 180 / 3.14159265358979323846;
    const beeloop::Vec3 rpy =
        (beeloop::kHoverOrientation.Conjugate() * start.orientation).RollPitchYaw();
    texts.push_back(fmt::format("{},{},{},{},{},{} (the plant's start)", start.position_world_m.x,
                                start.position_world_m.y, start.position_world_m.z,
                                rpy.x * kDegPerRad, rpy.y * kDegPerRad, rpy.z * kDegPerRad));
  }
  env->Start(ctx);
  sensor->Start(ctx);
  fs::create_directories(out_dir);
  int index = 0;
  for (std::size_t i = 0; i < parsed.size(); ++i) {
    const std::string& text = texts[i];
    const beeloop::Pose& pose = parsed[i];
    beeloop::Image rgb;
    env->Render(sensor->Camera(), pose, &rgb);
    beeloop::SensorFrame frame;
    sensor->Capture(0, pose, *env, &frame);
    WritePng(fs::path(out_dir) / fmt::format("rgb_{:03d}.png", index), rgb);
    WritePng(fs::path(out_dir) / fmt::format("sensor_{:03d}.png", index), frame.image);
    std::cout << fmt::format("pose {} -> {}/rgb_{:03d}.png, sensor_{:03d}.png\n", text, out_dir,
                             index, index);
    ++index;
  }
  return kExitOk;
}

/// `beeloop NAME args...` for a NAME this binary does not know: run beeloop-NAME.
/// The bench steps that need the chip live in beeloop-hardware:
/// `validate-sensor` is `beeloop-hardware validate-sensor`, and `calibrate
/// capture`, `calibrate fpn` and `calibrate latency` are `beeloop-hardware
/// capture`, `... fpn` and `... latency`.
int Dispatch(int argc, char** argv) {
  std::string name = argv[1];
  std::string subcommand;
  int first_arg = 2;
  if (name == "validate-sensor") {
    subcommand = name;
    name = "hardware";
  } else if (name == "calibrate" && argc > 2 &&
             (std::string(argv[2]) == "capture" || std::string(argv[2]) == "fpn" ||
              std::string(argv[2]) == "latency")) {
    subcommand = argv[2];
    name = "hardware";
    first_arg = 3;
  }
  const fs::path tool = SelfDirectory() / ("beeloop-" + name);
  if (!fs::exists(tool)) return -1;
  std::vector<char*> args;
  std::string tool_str = tool.string();
  args.push_back(tool_str.data());
  if (!subcommand.empty()) args.push_back(subcommand.data());
  for (int i = first_arg; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(tool_str.c_str(), args.data());
  std::perror("execv");
  return kExitFailed;
}

}  // namespace

int main(int argc, char** argv) {
  beeloop::cli::DefaultToOneRenderThread();  // before any plugin, and inherited by Dispatch's tools
  if (argc > 1 && argv[1][0] != '-') {
    const std::string first = argv[1];
    // This binary's own commands; anything else may be a beeloop-<name> tool.
    static const char* const kOwn[] = {"run",    "plugins", "validate", "plot",
                                       "flow",   "render",  "compare",  "plugin",
                                       "replay", "columns", "metrics"};
    if (std::find(std::begin(kOwn), std::end(kOwn), first) == std::end(kOwn)) {
      int rc = Dispatch(argc, argv);
      if (rc >= 0) return rc;
    }
  }
  CLI::App app{"beeloop: hardware-in-the-loop simulation of optical-flow hover for a robotic bee"};
  beeloop::cli::NameTool(app, "beeloop");
  app.set_version_flag("--version", beeloop::kVersionString);
  app.require_subcommand(1);
  app.footer(
      "More commands, each with its own --help:\n"
      "  sweep            Run a grid of closed loops (Table I), locally or on SLURM; summarise "
      "it\n"
      "  calibrate        Intensity LUTs for the virtual sensor; on a bench: capture, fpn, "
      "latency\n"
      "  hardware         Bench tools for the centeye_firefly sensor: probe, fpn, capture, "
      "latency\n"
      "  validate-sensor  Compare a bench's frames with the sensor model's (Fig. 9)\n"
      "docs/ in the source tree has the rest.");

  std::string config_path, output_dir;
  std::vector<std::string> overrides;
  bool quiet = false;
  auto* run = app.add_subcommand("run", "Run one closed loop from a YAML configuration");
  run->add_option("config", config_path, "Configuration file")->required();
  run->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  run->add_option("-o,--output", output_dir, "Run folder (overrides run.output_dir)");
  run->add_flag("-q,--quiet", quiet, "Print nothing on success");

  auto* validate = app.add_subcommand("validate", "Check a configuration without running it");
  validate->add_option("config", config_path, "Configuration file")->required();
  validate->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");
  bool print_resolved = false;
  validate->add_flag("--print", print_resolved, "Print the resolved configuration");

  std::string describe, reference_out;
  bool reference = false;
  auto* plugins = app.add_subcommand("plugins", "List plugins by slot, or describe one");
  plugins->add_option("--describe", describe, "Print the parameters of the plugin NAME");
  plugins->add_flag("--reference", reference, "Print the Markdown configuration reference");
  plugins->add_option("--reference-out", reference_out, "Write the reference to this file");

  std::string run_dir;
  auto* plot = app.add_subcommand("plot", "Redraw plot.png of a run folder (Fig. 10 style)");
  plot->add_option("run_dir", run_dir, "Run folder")->required()->check(CLI::ExistingDirectory);

  std::string image_a, image_b, algorithm = "lucas_kanade";
  std::vector<std::string> flow_params;
  double rate_hz = 100;
  std::string dense_out;
  auto* flow = app.add_subcommand("flow", "Mean optical flow between two images");
  flow->add_option("first", image_a, "First image (PNG, read as grey)")->required();
  flow->add_option("second", image_b, "Second image")->required();
  flow->add_option("-a,--algorithm", algorithm, "Flow plugin name (see `beeloop plugins`)");
  flow->add_option("-p,--param", flow_params, "Plugin parameter KEY=VALUE (repeatable)");
  flow->add_option("--rate-hz", rate_hz, "Frame rate for px/s")
      ->check(CLI::Validator(
          [](std::string& text) {
            double v = 0;
            std::size_t used = 0;
            try {
              v = std::stod(text, &used);
            } catch (...) {
              used = 0;
            }
            return used == text.size() && std::isfinite(v) && v > 0
                       ? std::string()
                       : "expected a finite number > 0, found '" + text + "'";
          },
          "POSITIVE"));
  flow->add_option("--dense", dense_out,
                   "Also write the dense field as a colour PNG (LK variants)");

  std::vector<std::string> poses;
  std::string render_out = "render";
  auto* render =
      app.add_subcommand("render", "Write what the bee sees (RGB and sensor PNG) at poses");
  render->add_option("config", config_path, "Configuration file (its environment and sensor)")
      ->required();
  render->add_option("--pose", poses,
                     "X,Z,PSI (m, m, rad) or X,Y,Z,ROLL,PITCH,YAW (m, deg about x_b, y_b, z_b from "
                     "hover) (repeatable; default: the plant's start pose)");
  render->add_option("-o,--output", render_out, "Output folder");
  render->add_option("--set", overrides, "Override a setting: SECTION.KEY=VALUE (repeatable)");

  std::vector<std::string> compare_dirs, compare_labels;
  std::string compare_png, compare_csv;
  std::string replay_run, replay_out, replay_sensor;
  bool replay_controller = false;
  auto* replay = app.add_subcommand(
      "replay", "Run a flow plugin (and controller) on a run's recorded frames (frames.bfl)");
  replay->add_option("run_dir", replay_run, "Run folder recorded with run.record_frames: true")
      ->required();
  replay->add_option("--set", overrides,
                     "Change the run's configuration: SECTION.KEY=VALUE, e.g. flow.plugin=NAME");
  replay->add_flag("--controller", replay_controller,
                   "Also run the controller on the replayed flow (its commands beside the run's)");
  replay->add_option("-o,--output", replay_out, "Output folder (default RUN/replay-<flow plugin>)");
  replay->add_option("--sensor", replay_sensor,
                     "A sensor of the run's sensors: after the first: its flow on its own frames "
                     "(frames-NAME.bfl)");

  bool metrics_python = false;
  auto* metrics_command = app.add_subcommand(
      "metrics", "List the keys of metrics.json (Markdown, or the Python names module)");
  metrics_command->add_flag("--python", metrics_python,
                            "Print core/python/beeloop_metrics.py instead of the Markdown table");
  bool columns_python = false;
  auto* columns = app.add_subcommand(
      "columns", "List the columns of timeseries.csv (Markdown, or the Python names module)");
  columns->add_flag("--python", columns_python,
                    "Print core/python/beeloop_columns.py instead of the Markdown table");

  auto* compare = app.add_subcommand(
      "compare", "Compare run folders (Fig. 10): a figure and a table of metrics and differences");
  compare
      ->add_option("run_dirs", compare_dirs,
                   "Run folders, two or more; differences are from the first")
      ->required();
  compare->add_option("-o,--output", compare_png, "Figure to write (PNG)")->required();
  compare->add_option("--csv", compare_csv, "Also write the table as CSV");
  compare
      ->add_option("--labels", compare_labels,
                   "Labels, comma-separated, one per run (default: folder name and sensor plugin)")
      ->delimiter(',');

  const beeloop::cli::PluginCommand plugin_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitBadInput;
  }

  return beeloop::cli::RunWithExitCodes([&] {
    if (*run) return RunCommand(config_path, overrides, output_dir, quiet);
    if (*validate) {
      PluginLoader loader;
      auto config = beeloop::LoadRunConfig(config_path, overrides, loader);
      if (print_resolved) std::cout << beeloop::ResolvedConfigYaml(config);
      // Configure every component too: plugins check what a schema cannot express.
      beeloop::Simulation check(std::move(config), loader);
      if (!print_resolved) std::cout << config_path << ": ok\n";
      return kExitOk;
    }
    if (*plugins) return PluginsCommand(describe, reference, reference_out);
    if (*plot) return Plot(run_dir);
    if (*flow) return FlowCommand(image_a, image_b, algorithm, flow_params, rate_hz, dense_out);
    if (*render) return RenderCommand(config_path, poses, render_out, overrides);
    if (*replay) {
      return ReplayCommand(replay_run, overrides, replay_controller, replay_out, replay_sensor);
    }
    if (*metrics_command) {
      std::cout << (metrics_python ? beeloop::RunMetricsPython() : beeloop::RunMetricsMarkdown());
      return kExitOk;
    }
    if (*columns) {
      std::cout << (columns_python ? beeloop::TimeSeriesColumnsPython()
                                   : beeloop::TimeSeriesColumnsMarkdown());
      return kExitOk;
    }
    if (*compare) {
      return beeloop::cli::CompareCommand(compare_dirs, compare_png, compare_csv, compare_labels);
    }
    if (plugin_command.selected()) return plugin_command.Run();
    return kExitOk;
  });
}
