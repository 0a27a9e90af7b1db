#pragma once
/// The host side of the bridge-board protocol (firmware/protocol.hpp): asks
/// the board who it is, sets the read-out mode, requests frames and takes
/// them off the serial link. Corrupted or missing messages are counted, never
/// delivered; a frame is handed out only when its CRC, its length, its
/// request and its geometry check out. Sequence numbers are compared modulo
/// 2^16: gaps, duplicates and reorders are counted apart.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "beeloop/core/types.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/hardware/serial_port.hpp"

namespace beeloop::hardware {

/// One frame as it came off the link.
struct LinkFrame {
  firmware::FrameInfo info;
  std::uint16_t sequence = 0;        ///< the board's message sequence number
  std::uint64_t device_time_us = 0;  ///< board clock when read-out began
  double host_receive_time_s = 0;    ///< CLOCK_MONOTONIC when the last byte arrived
  std::vector<std::uint8_t> pixels;  ///< info.rows x info.cols, row-major, upright
  /// The board read the frame and kept its pixels: its on-board flow came
  /// without kFlowFrameFollows (frame_every above 1). `pixels` is empty; the
  /// geometry is the one asked for, the rest the flow's.
  bool pixels_kept = false;
};

/// One flow answer as it came off the link (firmware 0.3 on).
struct LinkFlow {
  firmware::FlowPayload flow;
  std::uint16_t sequence = 0;  ///< the board's message sequence number
  std::uint64_t device_time_us =
      0;  ///< the header's: the frame's read-out start, or the host's send time
  double host_receive_time_s = 0;  ///< CLOCK_MONOTONIC when the last byte arrived
};

/// What the link has seen, for the run's metadata and per-tick columns.
struct LinkStats {
  std::uint64_t frames = 0;          ///< frames delivered
  std::uint64_t frames_kept = 0;     ///< frames the board read and kept the pixels of
  std::uint64_t flows = 0;           ///< flow answers delivered
  std::uint64_t commands = 0;        ///< hover-law commands delivered
  std::uint64_t sequence_gaps = 0;   ///< board messages never received (gaps in sequence)
  std::uint64_t duplicates = 0;      ///< board messages received a second time
  std::uint64_t reordered = 0;       ///< board messages received after a later one
  std::uint64_t stale_frames = 0;    ///< answers to an earlier request, dropped
  std::uint8_t foreign_version = 0;  ///< the other protocol version seen, if any
  std::uint64_t timeouts = 0;        ///< ReceiveFrame calls that ran out of time
  std::uint64_t board_errors = 0;    ///< kError messages from the board
  firmware::ParserCounters parser;   ///< framing, COBS, CRC, length errors
  std::string last_board_error;
};

class FireflyLink {
 public:
  explicit FireflyLink(SerialPort port);

  /// kHello -> kIdentify. Throws HardwareError kTimeout naming the device when
  /// nothing answers, kProtocol on a wrong protocol version.
  firmware::IdentifyPayload Identify(double timeout_s);

  /// kGetStatus -> kStatus: the board's counters, clock and stack since
  /// power-up. Throws HardwareError kProtocol when the board's firmware
  /// predates the message (0.1 answers kError) or the payload is malformed,
  /// kTimeout when nothing answers.
  firmware::StatusPayload Status(double timeout_s);

  /// kSetMode -> kAck. Throws HardwareError kProtocol with the chip's status
  /// text when the board refuses the mode.
  void SetMode(const firmware::SetModePayload& mode, double timeout_s);

  /// Sends kCapture; the answer is taken by ReceiveFrame.
  void RequestFrame();

  /// Waits up to timeout_s for the frame that answers the last RequestFrame,
  /// of any geometry. Returns false on timeout (counted). Throws kDisconnected
  /// when the link goes away.
  bool ReceiveFrame(LinkFrame* frame, double timeout_s);

  /// The same, checked against what was requested (`expected`: rows, cols,
  /// bin_rows, bin_cols). Returns kNone with the frame, or why there is none:
  /// kTimeout after timeout_s; at once, without waiting out the timeout,
  /// kCorrupt (a message as long as half the frame failed its checks: it was
  /// the frame), kGeometry or kBinning (the answer is not what was asked for)
  /// and kVersion (the board speaks another protocol version). The caller counts
  /// them by kind (FireflyDevice: DeviceStats::lost_by_kind). After a SetFlow
  /// of on-board flow with frame_every above 1, an on-board flow that answers
  /// the request with no frame to follow is kNone with `pixels_kept`
  /// (counted: frames_kept).
  FrameLoss ReceiveFrame(LinkFrame* frame, const firmware::FrameInfo& expected, double timeout_s);

  /// kSetFlow -> kAck: the flow the board computes from here on (algorithm
  /// kNone: none). Throws HardwareError kProtocol with the board's reason
  /// when it refuses (firmware before 0.3 has no flow), kTimeout when nothing answers.
  void SetFlow(const firmware::FlowConfigPayload& config, double timeout_s);

  /// Sends a frame for the board to take the flow of (co-processor): rows x
  /// cols pixels, at most firmware::kMaxFlowFramePixels. Returns its request
  /// sequence; the answer is taken by ReceiveFlow.
  std::uint16_t SendFlowFrame(std::uint16_t rows, std::uint16_t cols, const std::uint8_t* pixels);

  /// Waits up to timeout_s for the flow that answers the last request (a
  /// SendFlowFrame, or a RequestFrame with on-board flow). Returns kNone with
  /// the flow, or why there is none, by the rules of ReceiveFrame: kTimeout,
  /// kCorrupt (a message as long as half a flow answer failed its checks),
  /// kVersion. A late answer to an earlier request is dropped and counted
  /// (stale_frames).
  FrameLoss ReceiveFlow(LinkFlow* flow, double timeout_s);

  /// The on-board flow that came with the frame the last request was answered
  /// by (a board with flow set sends it just before the frame), taken once;
  /// false when none came with it.
  bool TakeOnBoardFlow(LinkFlow* flow);
  /// The board's clock at the read-out of the frame that answered request
  /// `sequence`, while it is among the last 64 frames and flows seen.
  [[nodiscard]] std::optional<std::uint64_t> DeviceTimeOfRequest(std::uint16_t sequence) const;

  /// kSetControl -> kAck: the hover law's K, limits and gains; zeroes the
  /// board's estimate. Throws as SetFlow.
  void SetControl(const firmware::HoverLawConfig& config, double timeout_s);
  /// Sends one tick's flow and attitude; returns its request sequence.
  std::uint16_t SendControlStep(const firmware::HoverLawInput& input);
  /// The command that answers the last SendControlStep, by ReceiveFlow's rules.
  FrameLoss ReceiveCommand(firmware::CommandPayload* command, double timeout_s);

  [[nodiscard]] const LinkStats& stats() const { return stats_; }
  [[nodiscard]] const std::string& path() const { return port_.path(); }

 private:
  void Send(firmware::MessageType type, const std::uint8_t* payload, std::uint32_t n);
  enum class Next : std::uint8_t { kMessage, kBadMessage, kTimeout };
  /// Next complete message within timeout_s: kMessage (valid; parser_ holds
  /// it), kBadMessage (one failed its checks; parser_ says how), kTimeout.
  Next NextMessage(double timeout_s);
  FrameLoss Receive(LinkFrame* frame, const firmware::FrameInfo* expected, double timeout_s);
  bool WaitFor(firmware::MessageType type, double timeout_s);
  /// Waits for the kAck of `acked` (the message `name`d in errors): throws
  /// kTimeout when none comes, kProtocol on another Ack, and on a board that
  /// does not know the message, kProtocol with `too_old` (why its firmware is).
  void AwaitAck(firmware::MessageType acked, const char* name, const std::string& too_old,
                double timeout_s);
  /// The reply of `type` (payload_bytes long, its request sequence first) to
  /// the last request, left in parser_; or why none came.
  FrameLoss ReceiveReply(firmware::MessageType type, std::size_t payload_bytes, double timeout_s);
  void NoteSequence(std::uint16_t sequence);

  SerialPort port_;
  std::vector<std::uint8_t> parse_buffer_;
  firmware::MessageParser parser_;
  std::vector<std::uint8_t> receive_chunk_;
  std::size_t chunk_begin_ = 0;
  std::size_t chunk_end_ = 0;
  std::vector<std::uint8_t> send_buffer_;
  std::vector<std::uint8_t> flow_frame_;  ///< a co-processor frame's payload, reused
  /// An on-board flow received while a frame was awaited.
  bool have_on_board_flow_ = false;
  /// The last SetFlow asked for on-board flow with frame_every above 1.
  bool keeps_pixels_ = false;
  LinkFlow on_board_flow_;
  /// The read-out times of recent frames and flows, by request sequence mod 64.
  struct RequestTime {
    bool known = false;
    std::uint16_t sequence = 0;
    std::uint64_t device_time_us = 0;
  };
  std::array<RequestTime, 64> request_times_{};
  void NoteRequestTime(std::uint16_t sequence, std::uint64_t device_time_us);
  std::uint16_t host_sequence_ = 0;
  std::uint16_t last_request_sequence_ = 0;
  bool have_board_sequence_ = false;
  std::uint16_t last_board_sequence_ = 0;
  /// Bit k: board message last_board_sequence_ - k was received (k < 64), so
  /// that a late message is told from a duplicate and taken off the gaps.
  std::uint64_t received_window_ = 0;
  LinkStats stats_;
};

}  // namespace beeloop::hardware
