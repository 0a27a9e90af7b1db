// IFlow plugin: optical flow computed on the FireflySmall bridge board
// (hardware/firmware/fixed_flow.hpp), the paper's algorithms in integer
// arithmetic. As a co-processor, each tick the sensor's frame goes to the
// board (kFlowFrame) and the board answers with the flow against the frame
// before (kFlow): any sensor plugin may feed it, virtual_firefly included.
// On board, with centeye_firefly reading the same board, the board computes
// the flow of each frame it reads and sends it with the frame. The swap is
// `flow.plugin: board_flow`. The board is the emulated one
// (the firmware core compiled for this host, on a pty) or a real one on a
// serial port, shared with board_hover when both name it. Lost answers follow the sensor link's
// rules: counted by kind, the last flow held, the run ended after max_consecutive_losses in a row.

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/cost_model.hpp"
#include "beeloop/core/measured_instructions.hpp"
#include "beeloop/core/plugin.hpp"
#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/firmware/fixed_flow.hpp"
#include "beeloop/hardware/board_answers.hpp"
#include "beeloop/hardware/board_params.hpp"
#include "beeloop/hardware/firefly_link.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/shared_board.hpp"

namespace {

namespace fw = beeloop::firmware;
namespace hw = beeloop::hardware;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

constexpr beeloop::ParamSpec kBoardFlowParams[] = {
    {"algorithm", beeloop::ParamType::kString, "", "image_interpolation", kNaN, kNaN,
     "image_interpolation|lucas_kanade",
     "The board's flow: Srinivasan's one-shot Image Interpolation (image_interpolation's "
     "defaults), or Lucas-Kanade on one level with one solve (lucas_kanade with "
     "pyramid_levels 1, iterations 1, turn_prior false)"},
    {"shift_px", beeloop::ParamType::kInt, "px", "1", 1, 4, nullptr,
     "image_interpolation: reference shift of the shifted copies"},
    {"border_px", beeloop::ParamType::kInt, "px", "0", 0, 64, nullptr,
     "image_interpolation: extra border left out on each side"},
    {"window_px", beeloop::ParamType::kInt, "px", "5", 3, 15, nullptr,
     "lucas_kanade: side of the square summation window (odd)"},
    {"min_eigenvalue", beeloop::ParamType::kDouble, "(levels/px)^2", "0", 0, 65535, nullptr,
     "The texture threshold, as the host plugin's; 0: the host plugin's default (0.05 for "
     "image_interpolation, 1.0 for lucas_kanade). Sent in Q16.16"},
    {"mode", beeloop::ParamType::kString, "", "auto", kNaN, kNaN, "auto|coprocessor|onboard",
     "coprocessor: each frame goes to the board, which answers with its flow; onboard: the "
     "board computes the flow of the frames it reads for the sensor (centeye_firefly on the "
     "same board) and sends it with each frame; auto: onboard when the sensor reads this "
     "board, coprocessor otherwise"},
    {"frame_every", beeloop::ParamType::kInt, "", "1", 1, 1000, nullptr,
     "On board: the board sends a frame's pixels with every Nth flow only (1: every frame), "
     "so the link carries flows and a frame to record every N ticks; the sensor slot's other "
     "frames carry their time and the board's flow without pixels "
     "(SensorFrame::image_on_device); unused in co-processor mode (auto with a sensor that "
     "reads no board: a replay), refused with mode coprocessor"},
    {"flow_timeout_s", beeloop::ParamType::kDouble, "s", "0.2", 0.001, 10, nullptr,
     "Longest wait for a frame's flow before it counts as lost (the frame's bytes at the "
     "link's rate, and the board's compute, must fit)"},
    {"max_consecutive_losses", beeloop::ParamType::kInt, "", "10", 0, 100000, nullptr,
     "Lost flows in a row that end the run (the flow is held over shorter gaps)"},
    {"emulator.byte_drop_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a byte from the board is lost"},
    {"emulator.bit_flip_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability a byte from the board has a bit flipped"},
    {"emulator.stall_rate", beeloop::ParamType::kDouble, "", "0", 0, 1, nullptr,
     "Emulated link: probability per message that the board stalls"},
    {"emulator.stall_s", beeloop::ParamType::kDouble, "s", "0.05", 0, 10, nullptr,
     "Emulated link: length of a stall"},
};

constexpr auto kParams = beeloop::JoinParams(kBoardFlowParams, hw::kBoardLinkParams,
                                             hw::kBoardCostParams, beeloop::kMcuHostParams);

/// Instructions per frame of the board's flow as the ARM binary executes it
/// (beeloop/core/measured_instructions.hpp), for a board that counts nothing
/// (the emulated one); the QEMU leg checks the table against the ARM binary's
/// own counts.
double ModelInstructions(fw::FlowAlgorithmId id, int width, int height) {
  const double pixels = static_cast<double>(width) * height;
  const auto code = id == fw::FlowAlgorithmId::kLucasKanade
                        ? beeloop::MeasuredCode::kLucasKanade
                        : beeloop::MeasuredCode::kImageInterpolation;
  return beeloop::MeasuredInstructionsPerPixel(code, pixels) * pixels;
}

std::uint32_t ToQ16(double v) { return static_cast<std::uint32_t>(std::lround(v * 65536.0)); }

class BoardFlowPlugin final : public beeloop::IFlow {
 private:
  void DoConfigure(const beeloop::ParameterSet& p) override {
    Close();
    config_ = {};
    const auto algorithm = p.GetChoice<fw::FlowAlgorithmId>(
        "algorithm", {{"image_interpolation", fw::FlowAlgorithmId::kImageInterpolation},
                      {"lucas_kanade", fw::FlowAlgorithmId::kLucasKanade}});
    config_.flow.algorithm = algorithm;
    config_.flow.shift_px = static_cast<std::uint8_t>(p.GetInt("shift_px"));
    config_.flow.border_px = static_cast<std::uint8_t>(p.GetInt("border_px"));
    const auto window = p.GetInt("window_px");
    if (window % 2 == 0) {
      throw beeloop::ParameterError("window_px",
                                    fmt::format("expected an odd side, found {}", window));
    }
    config_.flow.window_px = static_cast<std::uint8_t>(window);
    double min_eigenvalue = p.GetDouble("min_eigenvalue");
    if (min_eigenvalue == 0) {
      min_eigenvalue = algorithm == fw::FlowAlgorithmId::kLucasKanade ? 1.0 : 0.05;
    }
    config_.flow.min_eigenvalue_q16 = std::max<std::uint32_t>(1, ToQ16(min_eigenvalue));
    mode_ = p.GetChoice<Mode>(
        "mode",
        {{"auto", Mode::kAuto}, {"coprocessor", Mode::kCoprocessor}, {"onboard", Mode::kOnBoard}});
    endpoint_ = hw::ReadBoardEndpoint(p);
    flow_timeout_s_ = p.GetDouble("flow_timeout_s");
    frame_every_ = static_cast<std::uint16_t>(p.GetInt("frame_every"));
    if (mode_ == Mode::kCoprocessor && frame_every_ > 1) {
      throw beeloop::ParameterError(
          "frame_every", fmt::format("expected 1 with mode coprocessor (the host sends every "
                                     "frame), found {}: frame_every keeps pixels on a board "
                                     "that reads the sensor (mode onboard or auto)",
                                     frame_every_));
    }
    max_consecutive_losses_ = p.GetInt("max_consecutive_losses");
    endpoint_.faults.byte_drop_rate = p.GetDouble("emulator.byte_drop_rate");
    endpoint_.faults.bit_flip_rate = p.GetDouble("emulator.bit_flip_rate");
    endpoint_.faults.stall_rate = p.GetDouble("emulator.stall_rate");
    endpoint_.faults.stall_s = p.GetDouble("emulator.stall_s");
    energy_ = hw::ReadBoardEnergy(p);
    mcu_mass_mg_ = p.GetDouble("cost_mcu_mass_mg");
    mcu_static_mW_ = p.GetDouble("cost_mcu_static_mW");
  }

  void DoStart() override {
    Close();
    stats_ = {};
    try {
      hw::BoardEndpoint endpoint = endpoint_;
      endpoint.faults.seed = context().seed;
      board_ = hw::SharedBoard::Open(endpoint);
      identify_ = board_->identify();
      board_key_ = board_->key();
      on_board_ = mode_ == Mode::kOnBoard || (mode_ == Mode::kAuto && board_->reads_the_sensor());
      if (on_board_ && !board_->reads_the_sensor()) {
        throw hw::HardwareError(
            hw::HardwareError::Kind::kProtocol,
            fmt::format("mode onboard computes the flow of the frames the board reads for the "
                        "sensor, but no sensor reads the board at {}: use sensor.plugin "
                        "centeye_firefly with the same transport and device, or mode "
                        "coprocessor",
                        board_->key()));
      }
      // On board, the frames' pixels go with every frame_every-th flow; the
      // sensor slot takes every frame, those in between without pixels.
      config_.frame_every = on_board_ ? frame_every_ : 0;
      config_.flags = on_board_ ? fw::kFlowOnBoard : 0;
      config_.flow.focal_ratio_q16 = fw::kQ16One;
      Link().SetFlow(config_, endpoint_.connect_timeout_s);
    } catch (const std::exception& e) {
      Close();
      throw beeloop::Error(fmt::format("{} flow: {}", name(), e.what()));
    }
    focal_ratio_ = 1.0;
    sent_ = {};
    last_ = {};
    answers_ = hw::BoardAnswers("flows", max_consecutive_losses_);
    frames_seen_ = Link().stats().frames + Link().stats().frames_kept;
    from_board_ = false;
    interval_fallbacks_ = 0;
    width_ = height_ = 0;
  }

  void DoStop() override {
    if (board_) {
      // Leave the board computing no flow (a sensor may use it next); a board
      // that has gone away is not an error at the end of a run.
      try {
        fw::FlowConfigPayload off;
        off.flow.algorithm = fw::FlowAlgorithmId::kNone;
        Link().SetFlow(off, endpoint_.connect_timeout_s);
      } catch (const std::exception&) {
      }
    }
    Close();
  }

  void Close() {
    if (board_) {
      try {
        stats_ = Link().stats();  // for the metadata, written after Stop
      } catch (const hw::HardwareError&) {
        // The sensor that owned the link closed it first: the counts so far stay.
      }
    }
    board_.reset();  // the last plugin on the board closes it
  }
  /// The link's counts now, or as they were when it closed.
  hw::LinkStats LiveStats() const {
    if (!board_) return stats_;
    try {
      return board_->link().stats();
    } catch (const hw::HardwareError&) {
      return stats_;
    }
  }
  /// The board's link; throws HardwareError kDisconnected once its owner (the
  /// sensor whose link it is) closed it.
  hw::FireflyLink& Link() { return board_->link(); }

  /// Sends SetFlow again when the frames' pixel shape changes (the rotational
  /// field's focal ratio is part of the board's configuration).
  void FollowFocalRatio(const beeloop::SensorFrame& frame) {
    const double ratio = frame.focal_x_px / frame.focal_y_px;
    const double r = std::isfinite(ratio) && ratio > 0 ? ratio : 1.0;
    if (r == focal_ratio_) return;
    if (r < 1.0 / 16 || r > 16) {
      throw beeloop::Error(fmt::format(
          "{} flow: the sensor's focal ratio {} is outside the board's 1/16..16", name(), r));
    }
    config_.flow.focal_ratio_q16 = ToQ16(r);
    Link().SetFlow(config_, endpoint_.connect_timeout_s);
    focal_ratio_ = r;
  }

  /// The on-board flow that came with this tick's frame (kTimeout when none
  /// did), taken before any set-flow of this tick moves the link's last request.
  beeloop::FrameLoss TakeOnBoard(const beeloop::SensorFrame& frame, hw::LinkFlow* answer) {
    const bool taken = Link().TakeOnBoardFlow(answer);
    FollowFocalRatio(frame);  // for the frames after this one
    return taken ? beeloop::FrameLoss::kNone : beeloop::FrameLoss::kTimeout;
  }
  /// Whether this tick's frame is one the board read (the link delivered a
  /// frame since the last step). A frame the sensor made otherwise (the
  /// calibration's model pan renders through the sensor model) goes to the
  /// board as a co-processor frame.
  bool FrameCameFromTheBoard() {
    const hw::LinkStats& s = Link().stats();
    const std::uint64_t delivered = s.frames + s.frames_kept;
    const bool fresh = delivered != frames_seen_;
    frames_seen_ = delivered;
    return fresh;
  }
  /// The interval the board's flow spans: between the times of its two
  /// frames as the sensor gave them (exposures, with the sensor link's checks,
  /// else ticks), as the host's flow plugins take it; on board, when the
  /// previous frame never reached the host (read, then lost on the link),
  /// between the two read-outs on the board's clock. Without either, the loop
  /// periods between the frames' ticks (counted: interval_fallbacks), as the
  /// host's plugins fall back.
  double SpanSeconds(const fw::FlowPayload& f, const hw::LinkFlow& answer) {
    const Sent& previous = sent_[f.previous_request_sequence % sent_.size()];
    const Sent& now = sent_[f.request_sequence % sent_.size()];
    const bool both = previous.sequence == f.previous_request_sequence &&
                      now.sequence == f.request_sequence && previous.known && now.known;
    if (both && now.time_s > previous.time_s) return now.time_s - previous.time_s;
    if (from_board_) {
      const auto read_before = Link().DeviceTimeOfRequest(f.previous_request_sequence);
      if (read_before && answer.device_time_us > *read_before) {
        return static_cast<double>(answer.device_time_us - *read_before) * 1e-6;
      }
    }
    ++interval_fallbacks_;
    const double period = context().loop_period_s;
    return both ? std::max(1.0, std::round((now.tick_s - previous.tick_s) / period)) * period
                : period;
  }

  /// On board, a frame the board read and kept the pixels of is one whose
  /// flow the board sent: this plugin takes it (IFlow::TakesFramesOnDevice).
  bool DoTakesFramesOnDevice() const override { return on_board_; }

  beeloop::FlowEstimate DoStep(const beeloop::SensorFrame& frame) override {
    const int w = frame.image.width();
    const int h = frame.image.height();
    width_ = w;
    height_ = h;
    if (!on_board_ && static_cast<std::uint32_t>(w) * h > fw::kMaxFlowFramePixels) {
      // (On board, a frame the board did not read is sent to it all the same:
      // the sensor's frames are the board's region, within its buffer.)
      throw beeloop::Error(fmt::format(
          "{} flow: the sensor's {} x {} frames exceed the {} pixels the board takes as a "
          "co-processor (128 x 128): lower the sensor's resolution_px or bin",
          name(), w, h, fw::kMaxFlowFramePixels));
    }
    hw::LinkFlow answer;
    beeloop::FrameLoss loss = beeloop::FrameLoss::kNone;
    try {
      from_board_ = on_board_ && FrameCameFromTheBoard();
      if (frame.image_on_device && !from_board_) {
        throw beeloop::Error(
            fmt::format("{} flow at t = {} s: a frame kept on a board this link did not deliver",
                        name(), frame.time_s));
      }
      // The frame's time: its exposure when the sensor measured one, its tick else.
      const double frame_time_s =
          std::isfinite(frame.exposure_time_s) ? frame.exposure_time_s : frame.time_s;
      if (from_board_) {
        loss = TakeOnBoard(frame, &answer);
        if (loss == beeloop::FrameLoss::kNone) {
          sent_[answer.flow.request_sequence % sent_.size()] = {true, answer.flow.request_sequence,
                                                                frame_time_s, frame.time_s};
        }
      } else {
        FollowFocalRatio(frame);
        const std::uint16_t sequence = Link().SendFlowFrame(
            static_cast<std::uint16_t>(h), static_cast<std::uint16_t>(w), frame.image.data());
        sent_[sequence % sent_.size()] = {true, sequence, frame_time_s, frame.time_s};
        loss = Link().ReceiveFlow(&answer, flow_timeout_s_);
      }
    } catch (const hw::HardwareError& e) {
      throw beeloop::Error(fmt::format("{} flow at t = {} s: {}", name(), frame.time_s, e.what()));
    }
    if (loss != beeloop::FrameLoss::kNone) {
      answers_.Lost(loss, fmt::format("{} flow", name()), frame.time_s);
      beeloop::FlowEstimate held = last_;
      held.time_s = frame.time_s;
      return held;
    }
    const fw::FlowPayload& f = answer.flow;
    // A flow without a previous frame computed nothing: it stays out of the means.
    const bool pair = (f.flags & fw::kFlowNoPrevious) == 0;
    answers_.Answered(f.compute_us, f.cycles, (f.flags & fw::kFlowCountsInstructions) != 0, pair,
                      energy_);
    beeloop::FlowEstimate out;
    out.time_s = frame.time_s;
    // The flow spans from the frame the board held to this one: the interval
    // between the two, however many frames or answers were lost between.
    if (pair) {
      const double span_s = SpanSeconds(f, answer);
      const double rate_hz = 1.0 / span_s;
      out.flow_x_px_per_s = f.dx_q16 / 65536.0 * rate_hz;
      out.flow_y_px_per_s = f.dy_q16 / 65536.0 * rate_hz;
      out.confidence = f.confidence_q16 / 65536.0;
      out.valid_pixels = static_cast<int>(f.valid_pixels);
      if (f.flags & fw::kFlowRotationKnown) {
        out.rotation_x_px_per_s_per_radps = f.rotation_dx_q16 / 65536.0;
        out.rotation_y_px_per_s_per_radps = f.rotation_dy_q16 / 65536.0;
      }
    }
    last_ = out;
    return out;
  }

  /// board_flow_loss: why this tick's flow is held (FrameLoss codes, 0: none);
  /// board_compute_us and board_cycles: the flow's cost on the board (NaN when
  /// lost or not counted).
  std::vector<std::string> DoRecordColumns() const override {
    return hw::BoardAnswers::RecordColumns();
  }
  void DoRecordValues(std::vector<double>* out) const override { answers_.RecordValues(out); }

  /// Core cycles per frame: the board's own count (its cycles, or its
  /// instructions times cycles_per_instruction), or the measured model's.
  [[nodiscard]] double CyclesPerFrame() const {
    const double counted = answers_.MeanCycles();
    if (!std::isnan(counted)) return counted;
    if (width_ == 0) return kNaN;
    return energy_.Cycles(ModelInstructions(config_.flow.algorithm, width_, height_), true);
  }
  /// The flow slot's microcontroller is the board's: its package, its static
  /// power, and its cycles at the loop rate (1 uA/MHz is 1 pC a cycle).
  beeloop::CostEstimate DoCost() const override {
    const double cycles_per_s = CyclesPerFrame() / context().loop_period_s;
    return {mcu_mass_mg_, mcu_static_mW_ + energy_.Power_mW(cycles_per_s)};
  }

  std::vector<beeloop::MetadataEntry> DoMetadata() const override {
    const double cycles = CyclesPerFrame();
    std::vector<beeloop::MetadataEntry> m = {
        {"cycles_per_frame", "", {cycles}, 1, 1},
        {"cycles_source",
         std::isnan(answers_.MeanCycles()) ? "measured model (docs/data/board_instructions.csv)"
         : answers_.counts_instructions() ? "the board's instruction count x cycles_per_instruction"
                                          : "the board's cycle counter",
         {},
         0,
         0},
        {"required_clock_MHz", "", {cycles / context().loop_period_s * 1e-6}, 1, 1},
        {"algorithm", fw::ToString(config_.flow.algorithm), {}, 0, 0},
        {"mode", on_board_ ? "onboard" : "coprocessor", {}, 0, 0},
        {"frame_every", "", {on_board_ ? static_cast<double>(frame_every_) : kNaN}, 1, 1},
        {"board", identify_.board, {}, 0, 0},
        {"board_link", board_ ? board_->key() : board_key_, {}, 0, 0},
        {"firmware",
         fmt::format("{}.{}.{}", identify_.firmware_major, identify_.firmware_minor,
                     identify_.firmware_patch),
         {},
         0,
         0},
        {"interval_fallbacks", "", {static_cast<double>(interval_fallbacks_)}, 1, 1}};
    answers_.AppendMetadata(&m);
    {
      const hw::LinkStats s = LiveStats();
      m.push_back({"flows", "", {static_cast<double>(s.flows)}, 1, 1});
      m.push_back({"link_frames", "", {static_cast<double>(s.frames)}, 1, 1});
      m.push_back({"link_frames_kept", "", {static_cast<double>(s.frames_kept)}, 1, 1});
      m.push_back({"link_errors", "", {static_cast<double>(s.parser.errors)}, 1, 1});
      m.push_back({"sequence_gaps", "", {static_cast<double>(s.sequence_gaps)}, 1, 1});
      m.push_back({"duplicates", "", {static_cast<double>(s.duplicates)}, 1, 1});
      m.push_back({"stale_flows", "", {static_cast<double>(s.stale_frames)}, 1, 1});
    }
    return m;
  }

  struct Sent {
    bool known = false;
    std::uint16_t sequence = 0;
    double time_s = kNaN;  ///< the frame's exposure, or its tick
    double tick_s = kNaN;
  };

  enum class Mode { kAuto, kCoprocessor, kOnBoard };
  fw::FlowConfigPayload config_;
  Mode mode_ = Mode::kAuto;
  bool on_board_ = false;          ///< this run's: the board reads the sensor's frames
  std::uint16_t frame_every_ = 1;  ///< on board: pixels with every Nth flow
  bool from_board_ = false;        ///< this tick's frame is one the board read
  std::uint64_t frames_seen_ = 0;  ///< the link's frames delivered at the last step
  std::uint64_t interval_fallbacks_ = 0;
  hw::BoardEndpoint endpoint_;  ///< where the board is, and its emulated link's faults
  double flow_timeout_s_ = 0.2;
  std::int64_t max_consecutive_losses_ = 10;
  std::shared_ptr<hw::SharedBoard> board_;
  fw::IdentifyPayload identify_;
  hw::LinkStats stats_;    ///< the link's, kept when it closes
  std::string board_key_;  ///< "emulated" or the device path, for the metadata
  double focal_ratio_ = 1.0;
  /// The frames sent, by request sequence modulo 64: their times.
  std::array<Sent, 64> sent_{};
  beeloop::FlowEstimate last_;
  hw::BoardAnswers answers_;
  int width_ = 0;  ///< the frames' size, for the model's count
  int height_ = 0;
  hw::BoardEnergy energy_;
  double mcu_mass_mg_ = 0;
  double mcu_static_mW_ = 0;
};

}  // namespace

BEELOOP_REGISTER_CLASS(beeloop::IFlow, BoardFlowPlugin, "board_flow",
                       "Optical flow computed on the bridge board (fixed point), as a "
                       "co-processor of any sensor",
                       kParams)
