#include "beeloop/firmware/firmware_core.hpp"

#include <cstring>

namespace beeloop::firmware {

SetModePayload ToSetModePayload(const ChipMode& m) {
  SetModePayload p;
  p.bin_rows = m.bin_rows;
  p.bin_cols = m.bin_cols;
  p.first_row = m.first_row;
  p.first_col = m.first_col;
  p.rows = m.rows;
  p.cols = m.cols;
  return p;
}

ChipMode ToChipMode(const SetModePayload& p) {
  return ChipMode{p.bin_rows, p.bin_cols, p.first_row, p.first_col, p.rows, p.cols};
}

FirmwareCore::FirmwareCore(const BoardHal& hal, const FirmwareBuffers& buffers)
    : hal_(hal),
      buffers_(buffers),
      chip_(*hal.bus),
      parser_(buffers.receive, buffers.receive_capacity),
      writer_(*hal.serial) {}

void FirmwareCore::PowerUp() {
  chip_.Init();
  probe_status_ = chip_.Probe(&probe_);
  (void)chip_.SetMode(ChipMode{2, 2, 0, 0, kRows, kColumns});
  streaming_ = false;
  readout_ = {};
  capture_waiting_ = false;
  flow_ = {};
  flow_.flow.algorithm = FlowAlgorithmId::kNone;
  previous_source_ = FrameSource::kNone;
  hover_ = {};
}

void FirmwareCore::Poll(std::size_t max_bytes) {
  for (std::size_t i = 0; i < max_bytes; ++i) {
    const int byte = hal_.serial->ReadByte();
    if (byte < 0) break;
    if (parser_.Push(static_cast<std::uint8_t>(byte)) == MessageParser::Event::kMessage) {
      Handle(parser_.header(), parser_.payload());
    }
  }
  if (!readout_.active && capture_waiting_) {
    capture_waiting_ = false;
    BeginReadOut(waiting_sequence_);
  }
  if (!readout_.active && streaming_) {
    const std::uint64_t now = hal_.clock->MicrosNow();
    if (now >= next_frame_us_) {
      // Fixed-rate schedule; after falling behind, restart from now rather than burst.
      next_frame_us_ += stream_period_us_;
      if (next_frame_us_ <= now) next_frame_us_ = now + stream_period_us_;
      BeginReadOut(FrameInfo::kStreamed);
    }
  }
  if (readout_.active) {
    const std::uint64_t until = hal_.clock->MicrosNow() + hal_.readout_slice_us;
    do {
      StepReadOut();
    } while (readout_.active && hal_.clock->MicrosNow() < until);
  }
}

void FirmwareCore::Handle(const Header& header, const std::uint8_t* payload) {
  const std::uint32_t n = header.payload_length;
  switch (header.type) {
    case MessageType::kHello:
      SendIdentify();
      return;
    case MessageType::kSetMode: {
      SetModePayload mode;
      if (!DecodeSetMode(payload, n, &mode)) {
        SendError(ErrorCode::kBadPayload, header.type, "SetMode payload malformed");
        return;
      }
      // A frame half read in the old mode cannot be finished in the new one.
      if (readout_.active) {
        readout_.active = false;
        if (readout_.request_sequence != FrameInfo::kStreamed) {
          SendError(ErrorCode::kChip, MessageType::kCapture,
                    "read-out abandoned: the mode changed before the frame was read");
        }
      }
      // Everything is checked before anything is applied: a refused mode
      // leaves the chip as it was.
      const ChipMode chip_mode = ToChipMode(mode);
      ChipStatus status = ValidateMode(chip_mode);
      if (status == ChipStatus::kOk && chip_mode.output_pixels() > buffers_.frame_capacity) {
        status = ChipStatus::kBufferTooSmall;
      }
      for (std::uint8_t i = 0; i < mode.bias_count && status == ChipStatus::kOk; ++i) {
        BusWrite unused;
        if (!EncodeWrite(mode.bias_address[i], mode.bias_value[i], &unused)) {
          status = ChipStatus::kBadRegister;
        }
      }
      if (status == ChipStatus::kOk) status = chip_.SetMode(chip_mode);
      for (std::uint8_t i = 0; i < mode.bias_count && status == ChipStatus::kOk; ++i) {
        const std::uint8_t addr = mode.bias_address[i];
        status = IsVaultedRegister(addr) ? chip_.WriteVaultedRegister(addr, mode.bias_value[i])
                                         : chip_.WriteRegister(addr, mode.bias_value[i]);
      }
      SendAck(header.type, status);
      return;
    }
    case MessageType::kStartStream:
      if (n != 4) {
        SendError(ErrorCode::kBadPayload, header.type, "StartStream expects a u32 period_us");
        return;
      }
      stream_period_us_ = GetU32(payload);
      next_frame_us_ = hal_.clock->MicrosNow();
      streaming_ = true;
      SendAck(header.type, ChipStatus::kOk);
      return;
    case MessageType::kStopStream:
      streaming_ = false;
      SendAck(header.type, ChipStatus::kOk);
      return;
    case MessageType::kCapture:
      if (readout_.active) {
        capture_waiting_ = true;  // served when the frame under way is sent
        waiting_sequence_ = header.sequence;
      } else {
        BeginReadOut(header.sequence);
      }
      return;
    case MessageType::kGetStatus:
      SendStatus();
      return;
    case MessageType::kSetFlow:
      SetFlow(payload, n);
      return;
    case MessageType::kFlowFrame:
      TakeHostFrame(header, payload);
      return;
    case MessageType::kSetControl:
      SetControl(payload, n);
      return;
    case MessageType::kControlStep:
      StepControl(header, payload);
      return;
    default:
      SendError(ErrorCode::kUnknownType, header.type, "unknown message type");
      return;
  }
}

void FirmwareCore::SendIdentify() {
  IdentifyPayload id;
  id.firmware_major = kFirmwareMajor;
  id.firmware_minor = kFirmwareMinor;
  id.firmware_patch = kFirmwarePatch;
  id.chip_status = static_cast<std::uint8_t>(probe_status_);
  id.probe_sum_abs_change_codes = static_cast<std::uint16_t>(probe_.sum_abs_change_codes);
  id.array_rows = kRows;
  id.array_cols = kColumns;
  id.link_baud_hundreds = static_cast<std::uint16_t>(hal_.link_baud / 100);
  std::strncpy(id.board, hal_.board_name, sizeof id.board - 1);
  std::uint8_t bytes[IdentifyPayload::kBytes];
  EncodeIdentify(id, bytes);
  writer_.Begin(MessageType::kIdentify, sequence_++, sizeof bytes, hal_.clock->MicrosNow());
  writer_.Put(bytes, sizeof bytes);
  (void)writer_.End();
}

StatusPayload FirmwareCore::Status() const {
  StatusPayload status;
  if (hal_.status != nullptr) hal_.status->FillStatus(&status);
  const std::uint64_t rejected = parser_.counters().errors;
  status.messages_rejected =
      rejected > 0xFFFFFFFEu ? 0xFFFFFFFEu : static_cast<std::uint32_t>(rejected);
  return status;
}

void FirmwareCore::SendStatus() {
  std::uint8_t bytes[StatusPayload::kBytes];
  EncodeStatus(Status(), bytes);
  writer_.Begin(MessageType::kStatus, sequence_++, sizeof bytes, hal_.clock->MicrosNow());
  writer_.Put(bytes, sizeof bytes);
  (void)writer_.End();
}

void FirmwareCore::SendAck(MessageType acked, ChipStatus status) {
  const std::uint8_t bytes[2] = {static_cast<std::uint8_t>(acked),
                                 static_cast<std::uint8_t>(status)};
  writer_.Begin(MessageType::kAck, sequence_++, sizeof bytes, hal_.clock->MicrosNow());
  writer_.Put(bytes, sizeof bytes);
  (void)writer_.End();
}

void FirmwareCore::SendError(ErrorCode code, MessageType cause, const char* text) {
  const std::size_t length = std::strlen(text);
  const std::uint8_t head[2] = {static_cast<std::uint8_t>(code), static_cast<std::uint8_t>(cause)};
  writer_.Begin(MessageType::kError, sequence_++, static_cast<std::uint32_t>(2 + length),
                hal_.clock->MicrosNow());
  writer_.Put(head, sizeof head);
  writer_.Put(reinterpret_cast<const std::uint8_t*>(text), length);
  (void)writer_.End();
}

// A chip that cannot be read (not initialised, a buffer too small for the
// mode) is found by the first row's read, in the same pass.
void FirmwareCore::BeginReadOut(std::uint16_t request_sequence) {
  readout_ = {true, request_sequence, 0, hal_.clock->MicrosNow()};
}

void FirmwareCore::StepReadOut() {
  const ChipStatus status =
      chip_.ReadRow(readout_.next_row, buffers_.frame, buffers_.frame_capacity);
  if (status != ChipStatus::kOk) {
    readout_.active = false;
    SendError(ErrorCode::kChip, MessageType::kCapture, ToString(status));
    return;
  }
  if (++readout_.next_row == chip_.mode().output_rows()) SendFrame();
}

void FirmwareCore::SetFlow(const std::uint8_t* payload, std::uint32_t n) {
  FlowConfigPayload config;
  if (!DecodeFlowConfig(payload, n, &config)) {
    SendError(ErrorCode::kBadPayload, MessageType::kSetFlow, "SetFlow expects 16 bytes");
    return;
  }
  if (config.flow.algorithm != FlowAlgorithmId::kNone) {
    const FlowConfigStatus status = ValidateFlowConfig(config.flow);
    if (status != FlowConfigStatus::kOk) {
      SendError(ErrorCode::kBadPayload, MessageType::kSetFlow, ToString(status));
      return;
    }
    if (buffers_.previous == nullptr ||
        buffers_.flow_scratch_words < FlowScratchWords(FlowAlgorithmId::kLucasKanade, kColumns)) {
      SendError(ErrorCode::kBadPayload, MessageType::kSetFlow, "this board has no memory for flow");
      return;
    }
  }
  // The previous frame stays unless the flow itself changes: a new focal
  // ratio only reshapes the rotational response.
  const FlowConfig& a = flow_.flow;
  const FlowConfig& b = config.flow;
  const bool same_flow = a.algorithm == b.algorithm && a.shift_px == b.shift_px &&
                         a.border_px == b.border_px && a.window_px == b.window_px &&
                         a.min_eigenvalue_q16 == b.min_eigenvalue_q16 &&
                         flow_.flags == config.flags;
  // A new cadence starts with a frame: the first flow after it carries pixels.
  const bool same_cadence = same_flow && flow_.frame_every == config.frame_every;
  flow_ = config;
  if (!same_flow) previous_source_ = FrameSource::kNone;
  if (!same_cadence) flows_on_board_ = 0;
  SendAck(MessageType::kSetFlow, ChipStatus::kOk);
}

void FirmwareCore::TakeHostFrame(const Header& header, const std::uint8_t* payload) {
  FrameInfo info;
  if (!DecodeFrameInfo(payload, header.payload_length, &info) || info.rows == 0 || info.cols == 0) {
    SendError(ErrorCode::kBadPayload, MessageType::kFlowFrame,
              "FlowFrame's size disagrees with its geometry");
    return;
  }
  if (flow_.flow.algorithm == FlowAlgorithmId::kNone) {
    SendError(ErrorCode::kBadPayload, MessageType::kFlowFrame,
              "no flow set: send SetFlow before FlowFrame");
    return;
  }
  if (static_cast<std::uint32_t>(info.rows) * info.cols > kMaxFlowFramePixels) {
    SendError(ErrorCode::kBadPayload, MessageType::kFlowFrame,
              "FlowFrame larger than 128 x 128 pixels");
    return;
  }
  FlowPayload flow;
  ComputeFlow(FrameSource::kHost, header.sequence, payload + FrameInfo::kBytes, info.rows,
              info.cols, &flow);
  flow.frame_index = host_frames_++;
  SendFlow(flow, header.timestamp_us);
}

void FirmwareCore::ComputeFlow(FrameSource source, std::uint16_t request_sequence,
                               const std::uint8_t* pixels, std::uint16_t rows, std::uint16_t cols,
                               FlowPayload* out) {
  *out = {};
  out->algorithm = flow_.flow.algorithm;
  out->request_sequence = request_sequence;
  out->previous_request_sequence = previous_request_;
  const std::size_t size = static_cast<std::size_t>(rows) * cols;
  if (previous_source_ != source || previous_rows_ != rows || previous_cols_ != cols) {
    out->flags = kFlowNoPrevious;
  } else {
    const std::uint64_t start_us = hal_.clock->MicrosNow();
    const std::uint32_t start_cycles = hal_.cycles ? hal_.cycles->Cycles() : 0;
    FixedFlowResult result;
    const GrayView previous{buffers_.previous, cols, rows, cols};
    const GrayView current{pixels, cols, rows, cols};
    const FlowConfigStatus status = ComputeFixedFlow(
        flow_.flow, previous, current, buffers_.flow_scratch, buffers_.flow_scratch_words, &result);
    out->cycles = hal_.cycles ? hal_.cycles->Cycles() - start_cycles : FlowPayload::kUnknown;
    if (hal_.cycles != nullptr && hal_.cycles_are_instructions)
      out->flags |= kFlowCountsInstructions;
    out->compute_us = static_cast<std::uint32_t>(hal_.clock->MicrosNow() - start_us);
    // A frame too small for the flow's border counts as one without texture.
    if (status == FlowConfigStatus::kOk) {
      out->dx_q16 = result.dx_q16;
      out->dy_q16 = result.dy_q16;
      out->rotation_dx_q16 = result.rotation_dx_q16;
      out->rotation_dy_q16 = result.rotation_dy_q16;
      out->valid_pixels = result.valid_pixels;
      out->confidence_q16 = result.confidence_q16;
      if (result.rotation_known) out->flags |= kFlowRotationKnown;
    }
  }
  if (size <= buffers_.previous_capacity) {
    std::memcpy(buffers_.previous, pixels, size);
    previous_source_ = source;
    previous_rows_ = rows;
    previous_cols_ = cols;
    previous_request_ = request_sequence;
  } else {
    previous_source_ = FrameSource::kNone;
  }
}

void FirmwareCore::SendFlow(const FlowPayload& flow, std::uint64_t timestamp_us) {
  std::uint8_t bytes[FlowPayload::kBytes];
  EncodeFlow(flow, bytes);
  writer_.Begin(MessageType::kFlow, sequence_++, sizeof bytes, timestamp_us);
  writer_.Put(bytes, sizeof bytes);
  (void)writer_.End();
}

void FirmwareCore::SetControl(const std::uint8_t* payload, std::uint32_t n) {
  HoverLawConfig config;
  if (!DecodeHoverLawConfig(payload, n, &config)) {
    SendError(ErrorCode::kBadPayload, MessageType::kSetControl, "SetControl expects 80 bytes");
    return;
  }
  const HoverLawStatus status = ValidateHoverLaw(config);
  if (status != HoverLawStatus::kOk) {
    SendError(ErrorCode::kBadPayload, MessageType::kSetControl, ToString(status));
    return;
  }
  hover_.Configure(config);
  SendAck(MessageType::kSetControl, ChipStatus::kOk);
}

void FirmwareCore::StepControl(const Header& header, const std::uint8_t* payload) {
  HoverLawInput input;
  if (!DecodeHoverLawInput(payload, header.payload_length, &input)) {
    SendError(ErrorCode::kBadPayload, MessageType::kControlStep,
              "ControlStep expects 32 bytes with a finite period above 0");
    return;
  }
  if (!hover_.configured()) {
    SendError(ErrorCode::kBadPayload, MessageType::kControlStep,
              "no hover law set: send SetControl before ControlStep");
    return;
  }
  const std::uint64_t start_us = hal_.clock->MicrosNow();
  const std::uint32_t start_cycles = hal_.cycles ? hal_.cycles->Cycles() : 0;
  const HoverLawOutput out = hover_.Step(input);
  CommandPayload command;
  command.cycles = hal_.cycles ? hal_.cycles->Cycles() - start_cycles : FlowPayload::kUnknown;
  command.compute_us = static_cast<std::uint32_t>(hal_.clock->MicrosNow() - start_us);
  command.request_sequence = header.sequence;
  command.flags = static_cast<std::uint8_t>(
      (out.thrust_saturated ? kCommandThrustSaturated : 0) |
      (out.torque_saturated ? kCommandTorqueSaturated : 0) |
      (hal_.cycles != nullptr && hal_.cycles_are_instructions ? kCommandCountsInstructions : 0));
  command.thrust_N = out.thrust_N;
  command.torque_Nm = out.torque_Nm;
  for (int i = 0; i < 6; ++i) command.estimate[i] = out.estimate[i];
  std::uint8_t bytes[CommandPayload::kBytes];
  EncodeCommand(command, bytes);
  writer_.Begin(MessageType::kCommand, sequence_++, sizeof bytes, hal_.clock->MicrosNow());
  writer_.Put(bytes, sizeof bytes);
  (void)writer_.End();
}

void FirmwareCore::SendFrame() {
  readout_.active = false;
  const ChipMode& mode = chip_.mode();
  // The read-out's own time, before any flow is computed.
  const auto readout_us = static_cast<std::uint32_t>(hal_.clock->MicrosNow() - readout_.start_us);
  if (flow_.flow.algorithm != FlowAlgorithmId::kNone && (flow_.flags & kFlowOnBoard) != 0) {
    // On-board flow: the flow of every frame read, and the frame itself every
    // frame_every-th (the first of each run of frame_every).
    FlowPayload flow;
    ComputeFlow(FrameSource::kChip, readout_.request_sequence, buffers_.frame, mode.output_rows(),
                mode.output_cols(), &flow);
    flow.frame_index = frame_index_;
    const bool with_frame = flow_.frame_every != 0 && flows_on_board_ % flow_.frame_every == 0;
    ++flows_on_board_;
    if (with_frame) flow.flags |= kFlowFrameFollows;
    SendFlow(flow, readout_.start_us);
    if (!with_frame) {
      ++frame_index_;
      return;
    }
  }
  FrameInfo info;
  info.rows = mode.output_rows();
  info.cols = mode.output_cols();
  info.bin_rows = mode.bin_rows;
  info.bin_cols = mode.bin_cols;
  info.request_sequence = readout_.request_sequence;
  info.frame_index = frame_index_++;
  info.readout_us = readout_us;
  std::uint8_t head[FrameInfo::kBytes];
  EncodeFrameInfo(info, head);
  const std::size_t pixels = mode.output_pixels();
  writer_.Begin(MessageType::kFrame, sequence_++,
                static_cast<std::uint32_t>(FrameInfo::kBytes + pixels), readout_.start_us);
  writer_.Put(head, sizeof head);
  writer_.Put(buffers_.frame, pixels);
  (void)writer_.End();
}

}  // namespace beeloop::firmware
