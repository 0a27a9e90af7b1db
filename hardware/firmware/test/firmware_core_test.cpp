#include "beeloop/firmware/firmware_core.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include "beeloop/firmware/decoding_chip_bus.hpp"

namespace beeloop::firmware {
namespace {

/// A bus with a chip that answers each pixel read with (row + col) mod 256 and
/// responds to the probe's ADC-range step.
class ArithmeticChipBus final : public DecodingChipBus {
 public:
  std::uint8_t ReadPixel() override {
    if (resb() != 63) return 0;
    if (!textured) return static_cast<std::uint8_t>(row() + col());
    // A texture with gradients both ways, moved `phase` columns left per unit.
    const int r = row(), c = col() + phase;
    return static_cast<std::uint8_t>(((r * r) / 8 + (c * c) / 16 + 3 * r * c / 32) & 0xFF);
  }

  bool textured = false;
  int phase = 0;
};

class FakeSerial final : public SerialLink {
 public:
  int ReadByte() override {
    if (in.empty()) return -1;
    const int b = in.front();
    in.pop_front();
    return b;
  }
  void Write(const std::uint8_t* data, std::size_t n) override {
    out.insert(out.end(), data, data + n);
  }
  void Send(MessageType type, std::uint16_t seq, const std::vector<std::uint8_t>& payload) {
    struct Sink final : ByteSink {
      std::deque<std::uint8_t>* q;
      void Write(const std::uint8_t* d, std::size_t n) override { q->insert(q->end(), d, d + n); }
    } sink;
    sink.q = &in;
    MessageWriter w(sink);
    w.Begin(type, seq, static_cast<std::uint32_t>(payload.size()), 0);
    w.Put(payload.data(), payload.size());
    (void)w.End();
  }
  std::deque<std::uint8_t> in;
  std::vector<std::uint8_t> out;
};

class FakeClock final : public MicrosClock {
 public:
  std::uint64_t MicrosNow() override { return now_us; }
  std::uint64_t now_us = 1000;
};

struct Received {
  Header header;
  std::vector<std::uint8_t> payload;
};

class FirmwareCoreTest : public ::testing::Test {
 protected:
  FirmwareCoreTest()
      : core_(BoardHal{&bus_, &serial_, &clock_, "test-board"}, Buffers()),
        // A slice of 0 us: one row a pass (the fake clock stands still).
        row_core_(BoardHal{&bus_, &serial_, &clock_, "test-board", 0, nullptr, 0}, Buffers()),
        parse_(MessageParser::EncodedCapacity(kMaxPayloadBytes)),
        parser_(parse_.data(), parse_.size()) {
    core_.PowerUp();
    row_core_.PowerUp();
  }

  FirmwareBuffers Buffers() {
    return {receive_.data(),  receive_.size(),  frame_.data(),   frame_.size(),
            previous_.data(), previous_.size(), scratch_.data(), scratch_.size()};
  }

  /// Polls `core` until it is idle and returns what it sent.
  std::vector<Received> Drain(FirmwareCore& core) {
    do {
      core.Poll(100000);
    } while (core.busy());
    return Sent();
  }
  std::vector<Received> Drain() { return Drain(core_); }

  /// The messages written since the last call.
  std::vector<Received> Sent() {
    std::vector<Received> got;
    for (std::uint8_t b : serial_.out) {
      if (parser_.Push(b) == MessageParser::Event::kMessage) {
        got.push_back({parser_.header(),
                       {parser_.payload(), parser_.payload() + parser_.header().payload_length}});
      }
    }
    serial_.out.clear();
    return got;
  }

  ArithmeticChipBus bus_;
  FakeSerial serial_;
  FakeClock clock_;
  std::vector<std::uint8_t> receive_ =
      std::vector<std::uint8_t>(MessageParser::EncodedCapacity(kMaxFlowCommandPayload));
  std::vector<std::uint8_t> frame_ = std::vector<std::uint8_t>(kRows * kColumns);
  std::vector<std::uint8_t> previous_ = std::vector<std::uint8_t>(kRows * kColumns);
  std::vector<std::int32_t> scratch_ =
      std::vector<std::int32_t>(FlowScratchWords(FlowAlgorithmId::kLucasKanade, kColumns));
  FirmwareCore core_;
  FirmwareCore row_core_;  ///< the same board, reading one row a pass
  std::vector<std::uint8_t> parse_;
  MessageParser parser_;
};

TEST_F(FirmwareCoreTest, HelloIsAnsweredWithIdentify) {
  serial_.Send(MessageType::kHello, 0, {});
  const auto got = Drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.type, MessageType::kIdentify);
  IdentifyPayload id;
  ASSERT_TRUE(DecodeIdentify(got[0].payload.data(), got[0].payload.size(), &id));
  EXPECT_EQ(id.firmware_major, kFirmwareMajor);
  EXPECT_EQ(id.chip_status, static_cast<std::uint8_t>(ChipStatus::kOk));
  EXPECT_STREQ(id.board, "test-board");
  EXPECT_EQ(id.array_rows, 128);
  EXPECT_EQ(id.array_cols, 256);
}

TEST_F(FirmwareCoreTest, SetModeThenCaptureSendsTheRegion) {
  SetModePayload mode;
  mode.bin_rows = 4;
  mode.bin_cols = 8;
  mode.first_row = 8;
  mode.first_col = 16;
  mode.rows = 8;
  mode.cols = 16;
  std::vector<std::uint8_t> payload(64);
  payload.resize(EncodeSetMode(mode, payload.data()));
  serial_.Send(MessageType::kSetMode, 1, payload);
  serial_.Send(MessageType::kCapture, 2, {});
  const auto got = Drain();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].header.type, MessageType::kAck);
  EXPECT_THAT(got[0].payload, ::testing::ElementsAre(0x02, 0x00));
  ASSERT_EQ(got[1].header.type, MessageType::kFrame);
  EXPECT_EQ(got[1].header.timestamp_us, 1000u);
  FrameInfo info;
  ASSERT_TRUE(DecodeFrameInfo(got[1].payload.data(), got[1].payload.size(), &info));
  EXPECT_EQ(info.rows, 2);
  EXPECT_EQ(info.cols, 2);
  EXPECT_EQ(info.request_sequence, 2);
  // Upright: output (y, x) is physical (8 + 4 (1 - y), 16 + 8 (1 - x)) read back reversed.
  const std::uint8_t* px = got[1].payload.data() + FrameInfo::kBytes;
  EXPECT_EQ(px[0], 12 + 24);
  EXPECT_EQ(px[1], 12 + 16);
  EXPECT_EQ(px[2], 8 + 24);
  EXPECT_EQ(px[3], 8 + 16);
  // Board messages count up from the Identify-less start.
  EXPECT_EQ(static_cast<std::uint16_t>(got[1].header.sequence - got[0].header.sequence), 1);
}

TEST_F(FirmwareCoreTest, BadCommandsGetErrorsAndStreamingKeepsItsPeriod) {
  serial_.Send(static_cast<MessageType>(0x42), 0, {});
  serial_.Send(MessageType::kSetMode, 1, {1, 2, 3});
  SetModePayload bad;
  bad.bin_rows = 3;
  bad.rows = 9;
  bad.cols = 9;
  std::vector<std::uint8_t> payload(64);
  payload.resize(EncodeSetMode(bad, payload.data()));
  serial_.Send(MessageType::kSetMode, 2, payload);
  auto got = Drain();
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].header.type, MessageType::kError);
  EXPECT_EQ(got[0].payload[0], static_cast<std::uint8_t>(ErrorCode::kUnknownType));
  EXPECT_EQ(got[1].header.type, MessageType::kError);
  EXPECT_EQ(got[1].payload[0], static_cast<std::uint8_t>(ErrorCode::kBadPayload));
  EXPECT_EQ(got[2].header.type, MessageType::kAck);
  EXPECT_EQ(got[2].payload[1], static_cast<std::uint8_t>(ChipStatus::kBadMode));

  std::vector<std::uint8_t> period(4);
  PutU32(period.data(), 10000);
  serial_.Send(MessageType::kStartStream, 3, period);
  got = Drain();  // the Ack, and the first frame at once
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[1].header.type, MessageType::kFrame);
  clock_.now_us += 9999;
  EXPECT_TRUE(Drain().empty());
  clock_.now_us += 1;
  got = Drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.timestamp_us, 11000u);
  serial_.Send(MessageType::kStopStream, 4, {});
  clock_.now_us += 50000;
  got = Drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.type, MessageType::kAck);
  EXPECT_FALSE(core_.streaming());
}

TEST_F(FirmwareCoreTest, ARefusedModeLeavesTheChipAsItWas) {
  SetModePayload mode;
  mode.bin_rows = 8;
  mode.bin_cols = 8;
  mode.rows = 16;
  mode.cols = 16;
  mode.bias_count = 1;
  mode.bias_address[0] = reg::kVref;
  mode.bias_value[0] = 100;  // does not fit the 6-bit VREF
  std::vector<std::uint8_t> payload(64);
  payload.resize(EncodeSetMode(mode, payload.data()));
  serial_.Send(MessageType::kSetMode, 1, payload);
  serial_.Send(MessageType::kCapture, 2, {});
  const auto got = Drain();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].payload[1], static_cast<std::uint8_t>(ChipStatus::kBadRegister));
  FrameInfo info;
  ASSERT_TRUE(DecodeFrameInfo(got[1].payload.data(), got[1].payload.size(), &info));
  // Still the power-up mode: the whole array at 2 x 2.
  EXPECT_EQ(info.rows, 64);
  EXPECT_EQ(info.cols, 128);
}

// An unbinned frame is read a superpixel row per pass (a slice of 0 us): a
// command sent after the capture is answered before the frame, and the
// frame's bytes are the blocking read's.
TEST_F(FirmwareCoreTest, ACommandDuringAReadOutIsAnsweredBetweenRows) {
  SetModePayload mode;
  mode.rows = 128;
  mode.cols = 256;  // 1 x 1: 128 rows
  std::vector<std::uint8_t> payload(64);
  payload.resize(EncodeSetMode(mode, payload.data()));
  serial_.Send(MessageType::kSetMode, 1, payload);
  (void)Drain(row_core_);
  serial_.Send(MessageType::kCapture, 2, {});
  row_core_.Poll(100000);  // takes the capture, reads row 0
  EXPECT_TRUE(row_core_.busy());
  serial_.Send(MessageType::kHello, 3, {});
  serial_.Send(MessageType::kGetStatus, 4, {});
  row_core_.Poll(100000);
  auto got = Sent();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].header.type, MessageType::kIdentify);
  EXPECT_EQ(got[1].header.type, MessageType::kStatus);
  EXPECT_TRUE(row_core_.busy());
  // A second capture waits for the first frame, then is read in turn.
  serial_.Send(MessageType::kCapture, 5, {});
  got = Drain(row_core_);
  ASSERT_EQ(got.size(), 2u);
  FrameInfo first, second;
  ASSERT_TRUE(DecodeFrameInfo(got[0].payload.data(), got[0].payload.size(), &first));
  ASSERT_TRUE(DecodeFrameInfo(got[1].payload.data(), got[1].payload.size(), &second));
  EXPECT_EQ(first.request_sequence, 2);
  EXPECT_EQ(second.request_sequence, 5);
  EXPECT_EQ(first.rows, 128);
  // The bytes of FireflyChip::ReadFrame on the same bus and mode.
  ArithmeticChipBus bus;
  FireflyChip chip(bus);
  chip.Init();
  ASSERT_EQ(chip.SetMode(ToChipMode(mode)), ChipStatus::kOk);
  std::vector<std::uint8_t> blocking(128 * 256);
  ASSERT_EQ(chip.ReadFrame(blocking.data(), blocking.size()), ChipStatus::kOk);
  EXPECT_TRUE(
      std::equal(blocking.begin(), blocking.end(), got[0].payload.begin() + FrameInfo::kBytes));
  EXPECT_EQ(blocking[0], static_cast<std::uint8_t>(127 + 255));  // upright: the last pixel read
}

TEST_F(FirmwareCoreTest, ASetModeDuringAReadOutAbandonsItsFrameAndApplies) {
  SetModePayload full;
  full.rows = 128;
  full.cols = 256;
  std::vector<std::uint8_t> payload(64);
  payload.resize(EncodeSetMode(full, payload.data()));
  serial_.Send(MessageType::kSetMode, 1, payload);
  (void)Drain(row_core_);
  serial_.Send(MessageType::kCapture, 2, {});
  row_core_.Poll(100000);
  ASSERT_TRUE(row_core_.busy());
  SetModePayload binned = full;
  binned.bin_rows = binned.bin_cols = 8;
  payload.resize(64);
  payload.resize(EncodeSetMode(binned, payload.data()));
  serial_.Send(MessageType::kSetMode, 3, payload);
  serial_.Send(MessageType::kCapture, 4, {});
  const auto got = Drain(row_core_);
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[0].header.type, MessageType::kError);
  EXPECT_EQ(got[0].payload[0], static_cast<std::uint8_t>(ErrorCode::kChip));
  const std::string text(got[0].payload.begin() + 2, got[0].payload.end());
  EXPECT_EQ(text, "read-out abandoned: the mode changed before the frame was read");
  EXPECT_EQ(got[1].header.type, MessageType::kAck);
  FrameInfo info;
  ASSERT_TRUE(DecodeFrameInfo(got[2].payload.data(), got[2].payload.size(), &info));
  EXPECT_EQ(info.request_sequence, 4);
  EXPECT_EQ(info.rows, 16);
  EXPECT_EQ(info.bin_rows, 8);
}

// With the default 1 ms slice and a clock that stands still, one pass reads
// the whole frame: the slice bounds time, not rows.
TEST_F(FirmwareCoreTest, TheDefaultSliceReadsRowsForAMillisecondAPass) {
  serial_.Send(MessageType::kCapture, 1, {});
  core_.Poll(100000);
  EXPECT_FALSE(core_.busy());
  const auto got = Sent();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.type, MessageType::kFrame);
}

/// A board that reports fixed counters, as the STM32 board reports its UART's.
class FixedStatus final : public BoardStatusSource {
 public:
  void FillStatus(StatusPayload* s) override {
    s->serial_overruns = 3;
    s->serial_line_errors = 5;
    s->serial_rx_dropped = 7;
    s->serial_tx_dropped = 11;
    s->adc_timeouts = 13;
    s->stack_used_bytes = 1200;
    s->stack_size_bytes = 100000;
    s->core_clock_hz = 16'000'000;
    s->clock_source = ClockSource::kInternalNoPll;
    s->clock_flags = kClockExternalFailed | kClockPllFailed;
  }
};

TEST_F(FirmwareCoreTest, GetStatusCarriesTheBoardsCountersAndTheRejectedMessages) {
  // Without a status source every board field is unknown, and the core's own
  // count of refused messages is there: two corrupted messages, then a good one.
  // A changed byte near the end (the CRC), never made a delimiter: one rejected message each.
  auto corrupt = [&] {
    std::uint8_t& b = serial_.in[serial_.in.size() - 3];
    b = b == 0xFF ? 0xFE : static_cast<std::uint8_t>(b + 1);
  };
  serial_.Send(MessageType::kHello, 0, {});
  corrupt();
  serial_.Send(MessageType::kHello, 1, {});
  corrupt();
  serial_.Send(MessageType::kGetStatus, 2, {});
  auto got = Drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.type, MessageType::kStatus);
  StatusPayload st;
  ASSERT_TRUE(DecodeStatus(got[0].payload.data(), got[0].payload.size(), &st));
  EXPECT_EQ(st.messages_rejected, 2u);
  EXPECT_EQ(st.serial_overruns, StatusPayload::kUnknown);
  EXPECT_EQ(st.adc_timeouts, StatusPayload::kUnknown);
  EXPECT_EQ(st.clock_source, ClockSource::kUnknown);

  FixedStatus board;
  FirmwareCore with_status(BoardHal{&bus_, &serial_, &clock_, "test-board", 0, &board}, Buffers());
  with_status.PowerUp();
  serial_.Send(MessageType::kGetStatus, 3, {});
  const auto answers = Drain(with_status);
  ASSERT_EQ(answers.size(), 1u);
  ASSERT_TRUE(DecodeStatus(answers[0].payload.data(), answers[0].payload.size(), &st));
  EXPECT_EQ(st.serial_overruns, 3u);
  EXPECT_EQ(st.serial_line_errors, 5u);
  EXPECT_EQ(st.serial_rx_dropped, 7u);
  EXPECT_EQ(st.serial_tx_dropped, 11u);
  EXPECT_EQ(st.adc_timeouts, 13u);
  EXPECT_EQ(st.stack_used_bytes, 1200u);
  EXPECT_EQ(st.stack_size_bytes, 100000u);
  EXPECT_EQ(st.core_clock_hz, 16'000'000u);
  EXPECT_EQ(st.clock_source, ClockSource::kInternalNoPll);
  EXPECT_EQ(st.clock_flags, kClockExternalFailed | kClockPllFailed);
  EXPECT_EQ(st.messages_rejected, 0u);
}

std::vector<std::uint8_t> FlowConfigBytes(FlowAlgorithmId id, std::uint16_t frame_every = 1,
                                          std::uint8_t window_px = 5, bool on_board = false) {
  FlowConfigPayload config;
  config.flow.algorithm = id;
  config.flow.window_px = window_px;
  config.frame_every = frame_every;
  config.flags = on_board ? kFlowOnBoard : 0;
  std::vector<std::uint8_t> bytes(FlowConfigPayload::kBytes);
  EncodeFlowConfig(config, bytes.data());
  return bytes;
}

std::vector<std::uint8_t> FlowFrameBytes(const std::vector<std::uint8_t>& pixels,
                                         std::uint16_t rows, std::uint16_t cols) {
  FrameInfo info;
  info.rows = rows;
  info.cols = cols;
  std::vector<std::uint8_t> bytes(FrameInfo::kBytes);
  EncodeFrameInfo(info, bytes.data());
  bytes.insert(bytes.end(), pixels.begin(), pixels.end());
  return bytes;
}

// A smooth texture moved by (dx, dy) px per unit of t.
std::vector<std::uint8_t> Texture(int rows, int cols, double dx, double dy) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(rows) * cols);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      const double u = x - dx;
      const double v = y - dy;
      out[static_cast<std::size_t>(y) * cols + x] = static_cast<std::uint8_t>(
          128 + 60 * std::sin(0.31 * u + 0.17 * v) + 50 * std::cos(0.23 * v - 0.11 * u));
    }
  }
  return out;
}

FlowPayload DecodeFlowOf(const Received& r) {
  FlowPayload flow;
  EXPECT_EQ(r.header.type, MessageType::kFlow);
  EXPECT_TRUE(DecodeFlow(r.payload.data(), r.payload.size(), &flow));
  return flow;
}

// The co-processor: the host sends frames, the board answers each with the
// fixed-point flow against the previous one (ComputeFixedFlow's, through
// the messages), the first with none.
TEST_F(FirmwareCoreTest, CoProcessorFramesAreAnsweredWithTheirFlow) {
  for (const FlowAlgorithmId id :
       {FlowAlgorithmId::kImageInterpolation, FlowAlgorithmId::kLucasKanade}) {
    serial_.Send(MessageType::kSetFlow, 1, FlowConfigBytes(id));
    auto got = Drain();
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(got[0].header.type, MessageType::kAck);
    EXPECT_EQ(got[0].payload[0], static_cast<std::uint8_t>(MessageType::kSetFlow));
    EXPECT_EQ(core_.flow_config().flow.algorithm, id);
    const std::vector<std::uint8_t> a = Texture(48, 64, 0, 0);
    const std::vector<std::uint8_t> b = Texture(48, 64, 0.6, -0.3);
    serial_.Send(MessageType::kFlowFrame, 2, FlowFrameBytes(a, 48, 64));
    serial_.Send(MessageType::kFlowFrame, 3, FlowFrameBytes(b, 48, 64));
    got = Drain();
    ASSERT_EQ(got.size(), 2u);
    const FlowPayload first = DecodeFlowOf(got[0]);
    EXPECT_EQ(first.request_sequence, 2);
    EXPECT_EQ(first.flags, kFlowNoPrevious);
    EXPECT_EQ(first.confidence_q16, 0);
    const FlowPayload second = DecodeFlowOf(got[1]);
    EXPECT_EQ(second.request_sequence, 3);
    EXPECT_EQ(second.previous_request_sequence, 2);
    EXPECT_EQ(second.frame_index, first.frame_index + 1);
    EXPECT_EQ(second.algorithm, id);
    EXPECT_EQ(second.cycles, FlowPayload::kUnknown);  // this board counts no cycles
    FlowConfig config;
    config.algorithm = id;
    FixedFlowResult want;
    ASSERT_EQ(
        ComputeFixedFlow(config, GrayView{a.data(), 64, 48, 64}, GrayView{b.data(), 64, 48, 64},
                         scratch_.data(), scratch_.size(), &want),
        FlowConfigStatus::kOk);
    EXPECT_EQ(second.dx_q16, want.dx_q16);
    EXPECT_EQ(second.dy_q16, want.dy_q16);
    EXPECT_EQ(second.rotation_dx_q16, want.rotation_dx_q16);
    EXPECT_EQ(second.valid_pixels, want.valid_pixels);
    EXPECT_EQ(second.confidence_q16, want.confidence_q16);
    EXPECT_EQ(second.flags, kFlowRotationKnown);
    EXPECT_NEAR(second.dx_q16 / 65536.0, 0.6, 0.1);
    EXPECT_NEAR(second.dy_q16 / 65536.0, -0.3, 0.1);
    // A frame of another size starts again.
    serial_.Send(MessageType::kFlowFrame, 4, FlowFrameBytes(Texture(32, 32, 0, 0), 32, 32));
    got = Drain();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(DecodeFlowOf(got[0]).flags, kFlowNoPrevious);
  }
}

// A co-processor flow beside the chip's frames (the host's sensor reads the
// chip, the host sends frames for their flow): chip frames go out as frames,
// untouched by the flow, and the host's frames keep their previous frame.
TEST_F(FirmwareCoreTest, ACoProcessorFlowLeavesTheChipsFramesAlone) {
  serial_.Send(MessageType::kSetFlow, 1, FlowConfigBytes(FlowAlgorithmId::kImageInterpolation, 0));
  ASSERT_EQ(Drain().size(), 1u);
  const std::vector<std::uint8_t> a = Texture(32, 32, 0, 0);
  const std::vector<std::uint8_t> b = Texture(32, 32, 0.5, 0);
  serial_.Send(MessageType::kFlowFrame, 2, FlowFrameBytes(a, 32, 32));
  serial_.Send(MessageType::kCapture, 3, {});
  serial_.Send(MessageType::kFlowFrame, 4, FlowFrameBytes(b, 32, 32));
  const auto got = Drain();
  // The frame is read in slices, so the second flow frame may be answered first.
  ASSERT_EQ(got.size(), 3u);
  std::vector<FlowPayload> flows;
  int frames = 0;
  for (const Received& r : got) {
    if (r.header.type == MessageType::kFrame) {
      ++frames;  // the capture, as without flow
    } else {
      flows.push_back(DecodeFlowOf(r));
    }
  }
  EXPECT_EQ(frames, 1);
  ASSERT_EQ(flows.size(), 2u);
  const FlowPayload flow = flows[1].request_sequence == 4 ? flows[1] : flows[0];
  EXPECT_EQ(flow.request_sequence, 4);
  EXPECT_EQ(flow.flags & kFlowNoPrevious, 0);  // its previous is frame a, not the chip's
  EXPECT_EQ(flow.previous_request_sequence, 2);
  EXPECT_NEAR(flow.dx_q16 / 65536.0, 0.5, 0.1);
  // A new focal ratio alone keeps the previous frame.
  FlowConfigPayload ratio;
  ratio.flow.algorithm = FlowAlgorithmId::kImageInterpolation;
  ratio.flow.focal_ratio_q16 = 2 * kQ16One;
  ratio.frame_every = 0;
  std::vector<std::uint8_t> bytes(FlowConfigPayload::kBytes);
  EncodeFlowConfig(ratio, bytes.data());
  serial_.Send(MessageType::kSetFlow, 5, bytes);
  serial_.Send(MessageType::kFlowFrame, 6, FlowFrameBytes(a, 32, 32));
  const auto after = Drain();
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(DecodeFlowOf(after[1]).flags & kFlowNoPrevious, 0);
}

TEST_F(FirmwareCoreTest, FlowCommandsItCannotTakeAreRefusedByName) {
  auto error_text = [&](MessageType type, const std::vector<std::uint8_t>& payload) {
    serial_.Send(type, 9, payload);
    const auto got = Drain();
    EXPECT_EQ(got.size(), 1u);
    if (got.size() != 1 || got[0].header.type != MessageType::kError) return std::string("none");
    EXPECT_EQ(got[0].payload[1], static_cast<std::uint8_t>(type));
    return std::string(got[0].payload.begin() + 2, got[0].payload.end());
  };
  EXPECT_EQ(error_text(MessageType::kFlowFrame, FlowFrameBytes(Texture(8, 8, 0, 0), 8, 8)),
            "no flow set: send SetFlow before FlowFrame");
  EXPECT_EQ(error_text(MessageType::kSetFlow, {1, 2, 3}), "SetFlow expects 16 bytes");
  EXPECT_EQ(error_text(MessageType::kSetFlow, FlowConfigBytes(FlowAlgorithmId::kLucasKanade, 1, 4)),
            "window_px even or outside 3..15");
  EXPECT_EQ(error_text(MessageType::kSetFlow, FlowConfigBytes(static_cast<FlowAlgorithmId>(9))),
            "unknown flow algorithm");
  EXPECT_EQ(core_.flow_config().flow.algorithm, FlowAlgorithmId::kNone);  // nothing applied
  serial_.Send(MessageType::kSetFlow, 10, FlowConfigBytes(FlowAlgorithmId::kImageInterpolation));
  (void)Drain();
  std::vector<std::uint8_t> bad = FlowFrameBytes(Texture(8, 8, 0, 0), 8, 8);
  bad.pop_back();
  EXPECT_EQ(error_text(MessageType::kFlowFrame, bad),
            "FlowFrame's size disagrees with its geometry");
  // A board that lends no memory for flow says so.
  FirmwareBuffers small = Buffers();
  small.previous = nullptr;
  FirmwareCore bare(BoardHal{&bus_, &serial_, &clock_, "bare"}, small);
  bare.PowerUp();
  serial_.Send(MessageType::kSetFlow, 11, FlowConfigBytes(FlowAlgorithmId::kImageInterpolation));
  const auto got = Drain(bare);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(std::string(got[0].payload.begin() + 2, got[0].payload.end()),
            "this board has no memory for flow");
}

// On-board: every frame read is answered by its flow, and by the frame itself
// every frame_every-th; the flow is the fixed-point flow between the frames read.
TEST_F(FirmwareCoreTest, OnBoardFlowGoesWithEveryFrameAndTheFrameWithEveryNth) {
  bus_.textured = true;
  serial_.Send(MessageType::kSetFlow, 1,
               FlowConfigBytes(FlowAlgorithmId::kLucasKanade, 1, 5, true));
  (void)Drain();
  std::vector<std::vector<std::uint8_t>> frames;
  for (int i = 0; i < 2; ++i) {
    bus_.phase = 2 * i;  // 2 physical columns: one binned pixel
    serial_.Send(MessageType::kCapture, static_cast<std::uint16_t>(20 + i), {});
    const auto got = Drain();
    ASSERT_EQ(got.size(), 2u);
    const FlowPayload flow = DecodeFlowOf(got[0]);
    EXPECT_EQ(flow.request_sequence, 20 + i);
    EXPECT_TRUE(flow.flags & kFlowFrameFollows);
    ASSERT_EQ(got[1].header.type, MessageType::kFrame);
    FrameInfo info;
    ASSERT_TRUE(DecodeFrameInfo(got[1].payload.data(), got[1].payload.size(), &info));
    EXPECT_EQ(info.frame_index, flow.frame_index);
    frames.emplace_back(got[1].payload.begin() + FrameInfo::kBytes, got[1].payload.end());
    if (i == 0) {
      EXPECT_TRUE(flow.flags & kFlowNoPrevious);
      continue;
    }
    FlowConfig config;
    config.algorithm = FlowAlgorithmId::kLucasKanade;
    FixedFlowResult want;
    ASSERT_EQ(ComputeFixedFlow(config, GrayView{frames[0].data(), info.cols, info.rows, info.cols},
                               GrayView{frames[1].data(), info.cols, info.rows, info.cols},
                               scratch_.data(), scratch_.size(), &want),
              FlowConfigStatus::kOk);
    EXPECT_EQ(flow.dx_q16, want.dx_q16);
    EXPECT_EQ(flow.dy_q16, want.dy_q16);
    EXPECT_GT(want.valid_pixels, 100u);
    EXPECT_LT(flow.dx_q16, -kQ16One / 2);  // the texture moved left
  }
  // Every 3rd frame: flow, flow + frame alternate as 1 of 3.
  serial_.Send(MessageType::kSetFlow, 2,
               FlowConfigBytes(FlowAlgorithmId::kImageInterpolation, 3, 5, true));
  (void)Drain();
  std::vector<int> frames_with;
  for (int i = 0; i < 6; ++i) {
    serial_.Send(MessageType::kCapture, static_cast<std::uint16_t>(30 + i), {});
    const auto got = Drain();
    ASSERT_FALSE(got.empty());
    EXPECT_EQ(got[0].header.type, MessageType::kFlow);
    if (got.size() == 2) frames_with.push_back(i);
  }
  EXPECT_THAT(frames_with, ::testing::ElementsAre(0, 3));
  // A seventh read (a frame: 6 of every 3rd), then a new cadence, every 2nd:
  // it starts with a frame, whatever the count of the old one (7).
  serial_.Send(MessageType::kCapture, 36, {});
  EXPECT_EQ(Drain().size(), 2u);
  serial_.Send(MessageType::kSetFlow, 3,
               FlowConfigBytes(FlowAlgorithmId::kImageInterpolation, 2, 5, true));
  (void)Drain();
  for (int i = 0; i < 3; ++i) {
    serial_.Send(MessageType::kCapture, static_cast<std::uint16_t>(37 + i), {});
    EXPECT_EQ(Drain().size(), i % 2 == 0 ? 2u : 1u) << "read " << i << " of every 2nd";
  }
  // Flow off: frames alone again.
  serial_.Send(MessageType::kSetFlow, 4, FlowConfigBytes(FlowAlgorithmId::kNone));
  (void)Drain();
  serial_.Send(MessageType::kCapture, 40, {});
  const auto got = Drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.type, MessageType::kFrame);
}

std::vector<std::uint8_t> LawBytes(const HoverLawConfig& law) {
  std::vector<std::uint8_t> bytes(HoverLawConfig::kBytes);
  EncodeHoverLawConfig(law, bytes.data());
  return bytes;
}

std::vector<std::uint8_t> StepBytes(const HoverLawInput& input) {
  std::vector<std::uint8_t> bytes(HoverLawInput::kBytes);
  EncodeHoverLawInput(input, bytes.data());
  return bytes;
}

// The hover law by hand: x' = v / G_v, the position integrated, u = u_hover - K x,
// the limits, and a held tick.
TEST_F(FirmwareCoreTest, TheHoverLawAnswersEachStepWithItsCommand) {
  HoverLawConfig law;
  law.k[0][1] = 0.5F;   // thrust against x'
  law.k[1][5] = 0.25F;  // torque against psi'
  law.thrust_hover_N = 1.0F;
  law.thrust_min_N = 0.0F;
  law.thrust_max_N = 2.0F;
  law.torque_max_Nm = 1.0F;
  law.gain_u_px_per_m = -32.0F;
  law.gain_v_px_per_m = 32.0F;
  serial_.Send(MessageType::kSetControl, 1, LawBytes(law));
  auto got = Drain();
  ASSERT_EQ(got.size(), 1u);
  ASSERT_EQ(got[0].header.type, MessageType::kAck);
  EXPECT_EQ(got[0].payload[0], static_cast<std::uint8_t>(MessageType::kSetControl));
  auto step = [&](const HoverLawInput& in, std::uint16_t seq) {
    serial_.Send(MessageType::kControlStep, seq, StepBytes(in));
    const auto answer = Drain();
    EXPECT_EQ(answer.size(), 1u);
    CommandPayload c;
    EXPECT_EQ(answer[0].header.type, MessageType::kCommand);
    EXPECT_TRUE(DecodeCommand(answer[0].payload.data(), answer[0].payload.size(), &c));
    EXPECT_EQ(c.request_sequence, seq);
    return c;
  };
  HoverLawInput in;
  in.period_s = 0.01F;
  in.flow_v_px_per_s = 32.0F;       // x' = 1 m/s
  in.flow_u_px_per_s = 16.0F;       // y' = -0.5 m/s
  in.rotation_u_px_per_rad = 8.0F;  // 8 px/s per rad/s of psi' taken out of u
  in.psi_rad = 0.125F;
  in.psidot_radps = 0.5F;
  CommandPayload c = step(in, 2);
  EXPECT_FLOAT_EQ(c.estimate[1], 1.0F);
  EXPECT_FLOAT_EQ(c.estimate[3], (16.0F - 8.0F * 0.5F) / -32.0F);
  EXPECT_FLOAT_EQ(c.estimate[0], 0.01F);
  EXPECT_FLOAT_EQ(c.estimate[4], 0.125F);
  EXPECT_FLOAT_EQ(c.thrust_N, 1.0F - 0.5F);
  EXPECT_FLOAT_EQ(c.torque_Nm, -0.25F * 0.5F);
  EXPECT_EQ(c.flags, 0);
  EXPECT_EQ(c.cycles, FlowPayload::kUnknown);
  // Held: the velocity stays, the position moves on, the attitude is taken.
  in.flags = kControlHold;
  in.flow_v_px_per_s = 1000.0F;
  in.psidot_radps = 0.0F;
  c = step(in, 3);
  EXPECT_FLOAT_EQ(c.estimate[1], 1.0F);
  EXPECT_FLOAT_EQ(c.estimate[0], 0.02F);
  EXPECT_FLOAT_EQ(c.torque_Nm, 0.0F);
  // Beyond the limits: clamped and flagged.
  in.flags = 0;
  in.flow_v_px_per_s = 32.0F * 10;  // thrust 1 - 5 < 0
  in.psidot_radps = -8.0F;          // torque 2 > 1
  c = step(in, 4);
  EXPECT_FLOAT_EQ(c.thrust_N, 0.0F);
  EXPECT_FLOAT_EQ(c.torque_Nm, 1.0F);
  EXPECT_EQ(c.flags, kCommandThrustSaturated | kCommandTorqueSaturated);
}

TEST_F(FirmwareCoreTest, HoverLawCommandsItCannotTakeAreRefusedByName) {
  auto error_text = [&](MessageType type, const std::vector<std::uint8_t>& payload) {
    serial_.Send(type, 9, payload);
    const auto got = Drain();
    if (got.size() != 1 || got[0].header.type != MessageType::kError) return std::string("none");
    return std::string(got[0].payload.begin() + 2, got[0].payload.end());
  };
  HoverLawInput in;
  in.period_s = 0.01F;
  EXPECT_EQ(error_text(MessageType::kControlStep, StepBytes(in)),
            "no hover law set: send SetControl before ControlStep");
  HoverLawConfig law;
  law.thrust_max_N = 1.0F;
  law.torque_max_Nm = 1.0F;
  law.gain_u_px_per_m = 1.0F;
  EXPECT_EQ(error_text(MessageType::kSetControl, LawBytes(law)), "a flow gain is zero");
  law.gain_v_px_per_m = 1.0F;
  law.k[1][2] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(error_text(MessageType::kSetControl, LawBytes(law)),
            "a value of the hover law is not finite");
  law.k[1][2] = 0;
  law.thrust_min_N = 2.0F;
  EXPECT_EQ(error_text(MessageType::kSetControl, LawBytes(law)),
            "thrust_min above thrust_max, or torque_max not above 0");
  EXPECT_EQ(error_text(MessageType::kSetControl, {1, 2, 3}), "SetControl expects 80 bytes");
  law.thrust_min_N = 0;
  serial_.Send(MessageType::kSetControl, 10, LawBytes(law));
  ASSERT_EQ(Drain().size(), 1u);
  in.period_s = 0;
  EXPECT_EQ(error_text(MessageType::kControlStep, StepBytes(in)),
            "ControlStep expects 32 bytes with a finite period above 0");
}

}  // namespace
}  // namespace beeloop::firmware
