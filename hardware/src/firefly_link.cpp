#include "beeloop/hardware/firefly_link.hpp"

#include <fmt/format.h>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/hardware/hardware_error.hpp"

namespace beeloop::hardware {

namespace fw = beeloop::firmware;
using Kind = HardwareError::Kind;

namespace {

/// Appends to a vector: the host encodes a whole command, then writes it once.
class VectorSink final : public fw::ByteSink {
 public:
  explicit VectorSink(std::vector<std::uint8_t>* out) : out_(out) {}
  void Write(const std::uint8_t* data, std::size_t n) override {
    out_->insert(out_->end(), data, data + n);
  }

 private:
  std::vector<std::uint8_t>* out_;
};

constexpr double kWriteTimeout_s = 1.0;

}  // namespace

FireflyLink::FireflyLink(SerialPort port)
    : port_(std::move(port)),
      parse_buffer_(fw::MessageParser::EncodedCapacity(fw::kMaxPayloadBytes)),
      parser_(parse_buffer_.data(), parse_buffer_.size()),
      receive_chunk_(4096) {}

void FireflyLink::Send(fw::MessageType type, const std::uint8_t* payload, std::uint32_t n) {
  send_buffer_.clear();
  VectorSink sink(&send_buffer_);
  fw::MessageWriter writer(sink);
  last_request_sequence_ = host_sequence_;
  writer.Begin(type, host_sequence_++, n, static_cast<std::uint64_t>(MonotonicSeconds() * 1e6));
  if (n > 0) writer.Put(payload, n);
  (void)writer.End();
  port_.WriteAll(send_buffer_.data(), send_buffer_.size(), kWriteTimeout_s);
}

void FireflyLink::NoteSequence(std::uint16_t sequence) {
  if (!have_board_sequence_) {
    have_board_sequence_ = true;
    last_board_sequence_ = sequence;
    received_window_ = 1;
    return;
  }
  // The signed distance modulo 2^16: ahead of the last (gap of ahead - 1), the
  // last itself again, or behind it (a duplicate of, or a late, earlier message).
  const auto ahead =
      static_cast<std::int16_t>(static_cast<std::uint16_t>(sequence - last_board_sequence_));
  if (ahead > 0) {
    stats_.sequence_gaps += static_cast<std::uint64_t>(ahead - 1);
    received_window_ = ahead < 64 ? (received_window_ << ahead) | 1u : 1u;
    last_board_sequence_ = sequence;
    return;
  }
  const int behind = -ahead;
  if (behind >= 64) {
    ++stats_.reordered;  // too old to tell a duplicate from a late one
    return;
  }
  const std::uint64_t bit = std::uint64_t{1} << behind;
  if ((received_window_ & bit) != 0) {
    ++stats_.duplicates;
  } else {
    ++stats_.reordered;  // counted as a gap when its successor came: it was not lost
    received_window_ |= bit;
    if (stats_.sequence_gaps > 0) --stats_.sequence_gaps;
  }
}

FireflyLink::Next FireflyLink::NextMessage(double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  for (;;) {
    while (chunk_begin_ < chunk_end_) {
      const auto event = parser_.Push(receive_chunk_[chunk_begin_++]);
      if (event == fw::MessageParser::Event::kError) {
        stats_.parser = parser_.counters();
        if (parser_.last_error() == fw::ParseError::kVersion) {
          stats_.foreign_version = parser_.foreign_version();
        }
        return Next::kBadMessage;
      }
      if (event == fw::MessageParser::Event::kMessage) {
        stats_.parser = parser_.counters();
        NoteSequence(parser_.header().sequence);
        if (parser_.header().type == fw::MessageType::kError) {
          const std::uint32_t n = parser_.header().payload_length;
          const auto* p = parser_.payload();
          ++stats_.board_errors;
          stats_.last_board_error =
              n >= 2 ? std::string(reinterpret_cast<const char*>(p + 2), n - 2) : "";
        }
        return Next::kMessage;
      }
    }
    stats_.parser = parser_.counters();
    const double left = deadline - MonotonicSeconds();
    if (left <= 0) return Next::kTimeout;
    chunk_begin_ = 0;
    chunk_end_ = port_.Read(receive_chunk_.data(), receive_chunk_.size(), left);
  }
}

bool FireflyLink::WaitFor(fw::MessageType type, double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  for (Next next; (next = NextMessage(deadline - MonotonicSeconds())) != Next::kTimeout;) {
    if (next == Next::kBadMessage) continue;  // counted; the answer may still come
    if (parser_.header().type == type) return true;
    if (parser_.header().type == fw::MessageType::kError) {
      throw HardwareError(Kind::kProtocol, fmt::format("board on {} reported an error: {}",
                                                       port_.path(), stats_.last_board_error));
    }
  }
  return false;
}

fw::IdentifyPayload FireflyLink::Identify(double timeout_s) {
  Send(fw::MessageType::kHello, nullptr, 0);
  if (!WaitFor(fw::MessageType::kIdentify, timeout_s)) {
    if (stats_.foreign_version != 0) {
      throw HardwareError(
          Kind::kProtocol,
          fmt::format("the board on {} speaks protocol version {}, this host version {}: "
                      "flash the firmware of this beeloop (scripts/beeloop.sh firmware), or run "
                      "the beeloop its firmware came with",
                      port_.path(), stats_.foreign_version, fw::kProtocolVersion));
    }
    throw HardwareError(
        Kind::kTimeout,
        fmt::format("no answer on {} within {} s: expected an Identify message from the "
                    "FireflySmall bridge board (protocol v{}), found {} ({} messages that "
                    "failed their checks). Is the beeloop firmware flashed, and the baud rate "
                    "right?",
                    port_.path(), timeout_s, fw::kProtocolVersion,
                    stats_.parser.errors ? "only garbage" : "nothing", stats_.parser.errors));
  }
  fw::IdentifyPayload id;
  if (!fw::DecodeIdentify(parser_.payload(), parser_.header().payload_length, &id)) {
    throw HardwareError(
        Kind::kProtocol,
        fmt::format("board on {}: Identify payload of {} bytes, expected {}", port_.path(),
                    parser_.header().payload_length, fw::IdentifyPayload::kBytes));
  }
  return id;
}

fw::StatusPayload FireflyLink::Status(double timeout_s) {
  Send(fw::MessageType::kGetStatus, nullptr, 0);
  bool answered = false;
  try {
    answered = WaitFor(fw::MessageType::kStatus, timeout_s);
  } catch (const HardwareError& e) {
    throw HardwareError(Kind::kProtocol,
                        fmt::format("{} (firmware before 0.2 has no status message: flash this "
                                    "beeloop's, scripts/beeloop.sh firmware)",
                                    e.what()));
  }
  if (!answered) {
    throw HardwareError(Kind::kTimeout, fmt::format("board on {}: no answer to GetStatus within "
                                                    "{} s",
                                                    port_.path(), timeout_s));
  }
  fw::StatusPayload status;
  if (!fw::DecodeStatus(parser_.payload(), parser_.header().payload_length, &status)) {
    throw HardwareError(
        Kind::kProtocol,
        fmt::format("board on {}: Status payload of {} bytes (or an unknown clock source), "
                    "expected {}",
                    port_.path(), parser_.header().payload_length, fw::StatusPayload::kBytes));
  }
  return status;
}

void FireflyLink::SetMode(const fw::SetModePayload& mode, double timeout_s) {
  std::uint8_t payload[fw::SetModePayload::kFixedBytes + 2 * fw::SetModePayload::kMaxBiases];
  const std::size_t n = fw::EncodeSetMode(mode, payload);
  Send(fw::MessageType::kSetMode, payload, static_cast<std::uint32_t>(n));
  if (!WaitFor(fw::MessageType::kAck, timeout_s)) {
    throw HardwareError(Kind::kTimeout, fmt::format("board on {}: no answer to SetMode within {} s",
                                                    port_.path(), timeout_s));
  }
  const auto* p = parser_.payload();
  if (parser_.header().payload_length != 2 ||
      p[0] != static_cast<std::uint8_t>(fw::MessageType::kSetMode)) {
    throw HardwareError(
        Kind::kProtocol,
        fmt::format("board on {}: expected the Ack of SetMode, found another Ack", port_.path()));
  }
  const auto status = static_cast<fw::ChipStatus>(p[1]);
  if (status != fw::ChipStatus::kOk) {
    throw HardwareError(
        Kind::kProtocol,
        fmt::format("board on {} refused mode {}x{} binning, rows {}+{}, cols {}+{}: {}",
                    port_.path(), mode.bin_rows, mode.bin_cols, mode.first_row, mode.rows,
                    mode.first_col, mode.cols, fw::ToString(status)));
  }
}

void FireflyLink::RequestFrame() { Send(fw::MessageType::kCapture, nullptr, 0); }

void FireflyLink::AwaitAck(fw::MessageType acked, const char* name, const std::string& too_old,
                           double timeout_s) {
  bool answered = false;
  try {
    answered = WaitFor(fw::MessageType::kAck, timeout_s);
  } catch (const HardwareError& e) {
    // A board that does not know the message names the firmware to flash.
    if (stats_.last_board_error != "unknown message type") throw;
    throw HardwareError(Kind::kProtocol,
                        fmt::format("{} ({}: flash this beeloop's, scripts/beeloop.sh firmware)",
                                    e.what(), too_old));
  }
  if (!answered) {
    throw HardwareError(Kind::kTimeout, fmt::format("board on {}: no answer to {} within {} s",
                                                    port_.path(), name, timeout_s));
  }
  const auto* p = parser_.payload();
  if (parser_.header().payload_length != 2 || p[0] != static_cast<std::uint8_t>(acked)) {
    throw HardwareError(Kind::kProtocol, fmt::format("board on {}: expected the Ack of {}, found "
                                                     "another Ack",
                                                     port_.path(), name));
  }
}

void FireflyLink::SetFlow(const fw::FlowConfigPayload& config, double timeout_s) {
  std::uint8_t payload[fw::FlowConfigPayload::kBytes];
  fw::EncodeFlowConfig(config, payload);
  Send(fw::MessageType::kSetFlow, payload, sizeof payload);
  AwaitAck(fw::MessageType::kSetFlow, "SetFlow",
           fmt::format("asked for {} on the board; firmware before 0.3 computes no flow",
                       fw::ToString(config.flow.algorithm)),
           timeout_s);
  // Only a board this link asked to keep pixels answers a capture with a
  // flow and no frame; from any other (a flow left set by an earlier process)
  // such a flow is kept for the flow slot and the frame still awaited.
  keeps_pixels_ = config.flow.algorithm != fw::FlowAlgorithmId::kNone &&
                  (config.flags & fw::kFlowOnBoard) != 0 && config.frame_every > 1;
}

std::uint16_t FireflyLink::SendFlowFrame(std::uint16_t rows, std::uint16_t cols,
                                         const std::uint8_t* pixels) {
  const std::size_t count = static_cast<std::size_t>(rows) * cols;
  if (count == 0 || count > fw::kMaxFlowFramePixels) {
    throw HardwareError(Kind::kProtocol,
                        fmt::format("board on {}: a {} x {} frame for its flow; the board takes "
                                    "1 to {} pixels",
                                    port_.path(), cols, rows, fw::kMaxFlowFramePixels));
  }
  flow_frame_.resize(fw::FrameInfo::kBytes + count);
  fw::FrameInfo info;
  info.rows = rows;
  info.cols = cols;
  fw::EncodeFrameInfo(info, flow_frame_.data());
  std::copy(pixels, pixels + count, flow_frame_.begin() + fw::FrameInfo::kBytes);
  const std::uint16_t sequence = host_sequence_;
  Send(fw::MessageType::kFlowFrame, flow_frame_.data(),
       static_cast<std::uint32_t>(flow_frame_.size()));
  return sequence;
}

FrameLoss FireflyLink::ReceiveReply(fw::MessageType type, std::size_t payload_bytes,
                                    double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  const std::size_t message_bytes = fw::kHeaderBytes + payload_bytes + fw::kCrcBytes;
  for (Next next; (next = NextMessage(deadline - MonotonicSeconds())) != Next::kTimeout;) {
    if (next == Next::kBadMessage) {
      if (parser_.last_error() == fw::ParseError::kVersion) return FrameLoss::kVersion;
      if (parser_.last_error_bytes() >= message_bytes / 2) return FrameLoss::kCorrupt;
      continue;
    }
    const fw::Header& h = parser_.header();
    if (h.type == fw::MessageType::kError) {
      // A refusal of this request ends the wait; a late error about an
      // earlier one is counted (NextMessage) and passed over.
      const std::uint8_t* p = parser_.payload();
      const bool ours = h.payload_length >= 2 &&
                        p[1] == static_cast<std::uint8_t>(type == fw::MessageType::kFlow
                                                              ? fw::MessageType::kFlowFrame
                                                              : fw::MessageType::kControlStep);
      if (ours) {
        throw HardwareError(Kind::kProtocol, fmt::format("board on {} refused the request: {}",
                                                         port_.path(), stats_.last_board_error));
      }
      continue;
    }
    if (h.type != type) continue;
    // Every reply's payload starts with the request's sequence number.
    if (h.payload_length != payload_bytes) {
      ++stats_.board_errors;
      stats_.last_board_error = "reply of the wrong size";
      continue;
    }
    if (fw::GetU16(parser_.payload()) != last_request_sequence_) {
      ++stats_.stale_frames;  // a late answer to a request already given up on
      continue;
    }
    return FrameLoss::kNone;
  }
  ++stats_.timeouts;
  return FrameLoss::kTimeout;
}

FrameLoss FireflyLink::ReceiveFlow(LinkFlow* flow, double timeout_s) {
  const FrameLoss loss = ReceiveReply(fw::MessageType::kFlow, fw::FlowPayload::kBytes, timeout_s);
  if (loss != FrameLoss::kNone) return loss;
  if (!fw::DecodeFlow(parser_.payload(), parser_.header().payload_length, &flow->flow)) {
    ++stats_.board_errors;
    stats_.last_board_error = "flow answer with an unknown algorithm";
    return FrameLoss::kCorrupt;
  }
  flow->sequence = parser_.header().sequence;
  flow->device_time_us = parser_.header().timestamp_us;
  flow->host_receive_time_s = MonotonicSeconds();
  ++stats_.flows;
  return FrameLoss::kNone;
}

void FireflyLink::NoteRequestTime(std::uint16_t sequence, std::uint64_t device_time_us) {
  request_times_[sequence % request_times_.size()] = {true, sequence, device_time_us};
}

std::optional<std::uint64_t> FireflyLink::DeviceTimeOfRequest(std::uint16_t sequence) const {
  const RequestTime& t = request_times_[sequence % request_times_.size()];
  if (!t.known || t.sequence != sequence) return std::nullopt;
  return t.device_time_us;
}

bool FireflyLink::TakeOnBoardFlow(LinkFlow* flow) {
  if (!have_on_board_flow_ || on_board_flow_.flow.request_sequence != last_request_sequence_) {
    return false;
  }
  *flow = on_board_flow_;
  have_on_board_flow_ = false;
  return true;
}

void FireflyLink::SetControl(const fw::HoverLawConfig& config, double timeout_s) {
  std::uint8_t payload[fw::HoverLawConfig::kBytes];
  fw::EncodeHoverLawConfig(config, payload);
  Send(fw::MessageType::kSetControl, payload, sizeof payload);
  AwaitAck(fw::MessageType::kSetControl, "SetControl", "firmware before 0.3 has no hover law",
           timeout_s);
}

std::uint16_t FireflyLink::SendControlStep(const fw::HoverLawInput& input) {
  std::uint8_t payload[fw::HoverLawInput::kBytes];
  fw::EncodeHoverLawInput(input, payload);
  const std::uint16_t sequence = host_sequence_;
  Send(fw::MessageType::kControlStep, payload, sizeof payload);
  return sequence;
}

FrameLoss FireflyLink::ReceiveCommand(fw::CommandPayload* command, double timeout_s) {
  const FrameLoss loss =
      ReceiveReply(fw::MessageType::kCommand, fw::CommandPayload::kBytes, timeout_s);
  if (loss != FrameLoss::kNone) return loss;
  (void)fw::DecodeCommand(parser_.payload(), parser_.header().payload_length, command);
  ++stats_.commands;
  return FrameLoss::kNone;
}

bool FireflyLink::ReceiveFrame(LinkFrame* frame, double timeout_s) {
  return Receive(frame, nullptr, timeout_s) == FrameLoss::kNone;
}

FrameLoss FireflyLink::ReceiveFrame(LinkFrame* frame, const fw::FrameInfo& expected,
                                    double timeout_s) {
  return Receive(frame, &expected, timeout_s);
}

FrameLoss FireflyLink::Receive(LinkFrame* frame, const fw::FrameInfo* expected, double timeout_s) {
  const double deadline = MonotonicSeconds() + timeout_s;
  // A failed message at least this long was the frame asked for (a few
  // stray bytes between messages are shorter): give it up now.
  const std::size_t frame_bytes =
      expected ? fw::kHeaderBytes + fw::FrameInfo::kBytes +
                     static_cast<std::size_t>(expected->rows) * expected->cols + fw::kCrcBytes
               : 0;
  for (Next next; (next = NextMessage(deadline - MonotonicSeconds())) != Next::kTimeout;) {
    if (next == Next::kBadMessage) {
      if (expected == nullptr) continue;
      if (parser_.last_error() == fw::ParseError::kVersion) return FrameLoss::kVersion;
      if (parser_.last_error_bytes() >= frame_bytes / 2) return FrameLoss::kCorrupt;
      continue;
    }
    const fw::Header& h = parser_.header();
    if (h.type == fw::MessageType::kFlow) {
      // On-board flow: it comes just before its frame; kept for the flow slot.
      fw::FlowPayload payload;
      if (fw::DecodeFlow(parser_.payload(), h.payload_length, &payload)) {
        on_board_flow_ = {payload, h.sequence, h.timestamp_us, MonotonicSeconds()};
        have_on_board_flow_ = true;
        NoteRequestTime(payload.request_sequence, h.timestamp_us);
        ++stats_.flows;
        if (keeps_pixels_ && payload.request_sequence == last_request_sequence_ &&
            (payload.flags & fw::kFlowFrameFollows) == 0) {
          // frame_every above 1: the board read this request's frame and
          // keeps its pixels. The answer is the read-out, without them.
          frame->info = {};
          if (expected != nullptr) {
            frame->info.rows = expected->rows;
            frame->info.cols = expected->cols;
            frame->info.bin_rows = expected->bin_rows;
            frame->info.bin_cols = expected->bin_cols;
          }
          frame->info.request_sequence = payload.request_sequence;
          frame->info.frame_index = payload.frame_index;
          frame->sequence = h.sequence;
          frame->device_time_us = h.timestamp_us;  // the read-out's start
          frame->host_receive_time_s = MonotonicSeconds();
          frame->pixels.clear();
          frame->pixels_kept = true;
          ++stats_.frames_kept;
          return FrameLoss::kNone;
        }
      }
      continue;
    }
    if (h.type != fw::MessageType::kFrame) continue;  // errors are counted in NextMessage
    fw::FrameInfo info;
    if (!fw::DecodeFrameInfo(parser_.payload(), h.payload_length, &info)) {
      ++stats_.board_errors;
      stats_.last_board_error = "frame whose size disagrees with its geometry";
      continue;
    }
    if (info.request_sequence != last_request_sequence_) {
      ++stats_.stale_frames;  // a late answer to a request already given up on
      continue;
    }
    if (expected != nullptr) {
      if (info.rows != expected->rows || info.cols != expected->cols) return FrameLoss::kGeometry;
      if (info.bin_rows != expected->bin_rows || info.bin_cols != expected->bin_cols) {
        return FrameLoss::kBinning;
      }
    }
    NoteRequestTime(info.request_sequence, h.timestamp_us);
    frame->info = info;
    frame->sequence = h.sequence;
    frame->device_time_us = h.timestamp_us;
    frame->host_receive_time_s = MonotonicSeconds();
    const std::uint8_t* pixels = parser_.payload() + fw::FrameInfo::kBytes;
    frame->pixels.assign(pixels, pixels + static_cast<std::size_t>(info.rows) * info.cols);
    frame->pixels_kept = false;
    ++stats_.frames;
    return FrameLoss::kNone;
  }
  ++stats_.timeouts;
  return FrameLoss::kTimeout;
}

}  // namespace beeloop::hardware
