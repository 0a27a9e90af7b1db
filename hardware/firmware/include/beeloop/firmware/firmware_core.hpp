#pragma once
/// The bridge board's firmware: reads the FireflySmall through the chip
/// layer and serves the host over the byte protocol (protocol.hpp). Written
/// against a tiny HAL so that the same source runs on the microcontroller
/// (hardware/firmware/board/) and on the host, where the MCU emulator
/// (hardware/mcu_emulator.hpp) wires it to the chip emulator and a pty.
///
/// Portable and freestanding: no exceptions, no heap; the board supplies buffers.

#include <cstddef>
#include <cstdint>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/hover_law.hpp"
#include "beeloop/firmware/protocol.hpp"

namespace beeloop::firmware {

inline constexpr std::uint8_t kFirmwareMajor = 0;
inline constexpr std::uint8_t kFirmwareMinor = 3;  ///< 0.2: kGetStatus; 0.3: flow on the board
inline constexpr std::uint8_t kFirmwarePatch = 0;

/// The serial link to the host (USB CDC, a UART behind a USB bridge, a pty).
class SerialLink : public ByteSink {
 public:
  /// The next received byte, or -1 when none is waiting. Never blocks.
  virtual int ReadByte() = 0;

 protected:
  ~SerialLink() = default;
};

/// A free-running microsecond clock (wraps after 584,000 years).
class MicrosClock {
 public:
  MicrosClock() = default;
  MicrosClock(const MicrosClock&) = delete;
  MicrosClock& operator=(const MicrosClock&) = delete;
  virtual std::uint64_t MicrosNow() = 0;

 protected:
  ~MicrosClock() = default;
};

/// What the board knows of its own health, for kStatus: its UART's
/// counters, the chip bus's ADC timeouts, its clock and its stack. A field
/// the board does not keep stays StatusPayload::kUnknown.
class BoardStatusSource {
 public:
  BoardStatusSource() = default;
  BoardStatusSource(const BoardStatusSource&) = delete;
  BoardStatusSource& operator=(const BoardStatusSource&) = delete;
  /// Fills what the board knows; messages_rejected is the core's own.
  virtual void FillStatus(StatusPayload* status) = 0;

 protected:
  ~BoardStatusSource() = default;
};

/// A free-running count of the core's cycles (the Cortex-M's DWT CYCCNT; under
/// QEMU with -icount, its instructions), for the cost of each flow. 32 bits:
/// a difference is right across one wrap.
class CycleCounter {
 public:
  CycleCounter() = default;
  CycleCounter(const CycleCounter&) = delete;
  CycleCounter& operator=(const CycleCounter&) = delete;
  virtual std::uint32_t Cycles() = 0;

 protected:
  ~CycleCounter() = default;
};

struct BoardHal {
  ChipBus* bus = nullptr;
  SerialLink* serial = nullptr;
  MicrosClock* clock = nullptr;
  const char* board_name = "";  ///< up to 15 characters go into kIdentify
  /// The UART rate the board's link runs at, reported in kIdentify; 0 for a
  /// link without one (USB CDC).
  std::uint32_t link_baud = 0;
  BoardStatusSource* status = nullptr;  ///< kStatus's board fields; nullptr: all unknown
  /// How long one Poll reads rows of a frame before it looks for commands
  /// again, us: at least one row a pass. 1 ms keeps a command's wait short
  /// and the read-out as fast as in one piece; 0 reads one row a pass.
  std::uint32_t readout_slice_us = 1000;
  CycleCounter* cycles = nullptr;  ///< kFlow's cycles; nullptr: FlowPayload::kUnknown
  /// The counter counts instructions (QEMU's -icount), not core cycles.
  bool cycles_are_instructions = false;
};

/// Memory the board lends the firmware (static arrays on a microcontroller).
struct FirmwareBuffers {
  std::uint8_t* receive = nullptr;  ///< MessageParser::EncodedCapacity(kMaxCommandPayload)
  std::size_t receive_capacity = 0;
  std::uint8_t* frame = nullptr;  ///< the largest frame: 128 x 256 bytes
  std::size_t frame_capacity = 0;
  /// The flow's previous frame (as large as `frame`) and its scratch
  /// (FlowScratchWords(kLucasKanade, 256) words); nullptr: a board without
  /// the room refuses kSetFlow.
  std::uint8_t* previous = nullptr;
  std::size_t previous_capacity = 0;
  std::int32_t* flow_scratch = nullptr;
  std::size_t flow_scratch_words = 0;
};

/// A read-out mode as the kSetMode message carries it (no biases), and back.
[[nodiscard]] SetModePayload ToSetModePayload(const ChipMode& mode);
[[nodiscard]] ChipMode ToChipMode(const SetModePayload& payload);

/// Commands carry at most a SetControl (80 bytes; a SetMode with 16 biases has 44).
inline constexpr std::size_t kMaxCommandPayload = 96;
/// ... and a board that computes flow for the host takes kFlowFrame: the
/// receive buffer then holds MessageParser::EncodedCapacity(kMaxFlowCommandPayload).
inline constexpr std::size_t kMaxFlowCommandPayload = FrameInfo::kBytes + kMaxFlowFramePixels;

/// FirmwareBuffers' storage at the sizes a whole chip needs: its frame, the
/// largest co-processor frame in the receive buffer, Lucas-Kanade's scratch
/// at the chip's width. A board's static object (in .bss) or a host
/// emulator's member (value-initialised), viewed as the core takes it.
struct FullChipBuffers {
  std::uint8_t receive[MessageParser::EncodedCapacity(kMaxFlowCommandPayload)];
  std::uint8_t frame[kRows * kColumns];
  std::uint8_t previous[kRows * kColumns];
  std::int32_t flow_scratch[FlowScratchWords(FlowAlgorithmId::kLucasKanade, kColumns)];

  [[nodiscard]] FirmwareBuffers View() {
    return {.receive = receive,
            .receive_capacity = sizeof receive,
            .frame = frame,
            .frame_capacity = sizeof frame,
            .previous = previous,
            .previous_capacity = sizeof previous,
            .flow_scratch = flow_scratch,
            .flow_scratch_words = sizeof flow_scratch / sizeof flow_scratch[0]};
  }
};

class FirmwareCore {
 public:
  FirmwareCore(const BoardHal& hal, const FirmwareBuffers& buffers);

  /// Brings the chip up, probes it and selects the default mode (the whole
  /// array binned 2 x 2: 64 x 128 superpixels). Call once after reset.
  void PowerUp();

  /// One pass of the main loop: handle up to `max_bytes` received bytes,
  /// start a read-out if a capture waits or a streamed frame is due, and read
  /// superpixel rows of the read-out under way for up to
  /// BoardHal::readout_slice_us (one row at least; the frame is sent after its
  /// last row). Never waits for input. A command that arrives during a
  /// read-out is handled between two rows, not after the frame (an unbinned
  /// frame takes about 160 ms to read on the STM32F4 board): a capture is
  /// served after the frame under way (the latest one if several come), a
  /// SetMode abandons the read-out (its capture is answered with an error)
  /// and applies at once. Writing still blocks, within its bound, while the
  /// serial link's transmit buffer is full.
  void Poll(std::size_t max_bytes = 256);

  /// A read-out is under way or a capture waits for one: the main loop
  /// should poll again at once.
  [[nodiscard]] bool busy() const { return readout_.active || capture_waiting_; }
  [[nodiscard]] bool streaming() const { return streaming_; }
  [[nodiscard]] const ProbeResult& probe() const { return probe_; }
  [[nodiscard]] ChipStatus probe_status() const { return probe_status_; }
  [[nodiscard]] std::uint32_t frames_sent() const { return frame_index_; }
  /// The flow set by the last accepted kSetFlow (algorithm kNone: none).
  [[nodiscard]] const FlowConfigPayload& flow_config() const { return flow_; }
  [[nodiscard]] const ParserCounters& receive_counters() const { return parser_.counters(); }
  /// The kStatus payload as it would be sent now.
  [[nodiscard]] StatusPayload Status() const;

 private:
  void Handle(const Header& header, const std::uint8_t* payload);
  void SendIdentify();
  void SendStatus();
  void SendAck(MessageType acked, ChipStatus status);
  void SendError(ErrorCode code, MessageType cause, const char* text);
  void BeginReadOut(std::uint16_t request_sequence);
  void StepReadOut();
  void SendFrame();
  void SetFlow(const std::uint8_t* payload, std::uint32_t n);
  void TakeHostFrame(const Header& header, const std::uint8_t* payload);
  /// The flow from the previous frame of `source` to `pixels` (rows x cols),
  /// which then becomes the previous frame; fills everything but the request.
  enum class FrameSource : std::uint8_t { kNone, kChip, kHost };
  void ComputeFlow(FrameSource source, std::uint16_t request_sequence, const std::uint8_t* pixels,
                   std::uint16_t rows, std::uint16_t cols, FlowPayload* out);
  void SendFlow(const FlowPayload& flow, std::uint64_t timestamp_us);
  void SetControl(const std::uint8_t* payload, std::uint32_t n);
  void StepControl(const Header& header, const std::uint8_t* payload);

  BoardHal hal_;
  FirmwareBuffers buffers_;
  FireflyChip chip_;
  MessageParser parser_;
  MessageWriter writer_;
  ProbeResult probe_{};
  ChipStatus probe_status_ = ChipStatus::kNotInitialised;
  std::uint16_t sequence_ = 0;
  std::uint32_t frame_index_ = 0;
  bool streaming_ = false;
  std::uint32_t stream_period_us_ = 0;
  std::uint64_t next_frame_us_ = 0;
  /// The frame being read, one superpixel row per Poll.
  struct ReadOut {
    bool active = false;
    std::uint16_t request_sequence = 0;
    std::uint16_t next_row = 0;
    std::uint64_t start_us = 0;
  };
  ReadOut readout_;
  bool capture_waiting_ = false;  ///< a kCapture came during a read-out
  std::uint16_t waiting_sequence_ = 0;
  FlowConfigPayload flow_{};  ///< algorithm kNone until a kSetFlow
  HoverLaw hover_;            ///< configured by kSetControl
  /// Whose frame `previous` holds, and its size.
  FrameSource previous_source_ = FrameSource::kNone;
  std::uint16_t previous_rows_ = 0;
  std::uint16_t previous_cols_ = 0;
  std::uint16_t previous_request_ = 0;  ///< the request `previous` came in
  std::uint32_t host_frames_ = 0;       ///< kFlowFrame frames taken
  std::uint32_t flows_on_board_ = 0;    ///< chip frames with a flow since kSetFlow
};

}  // namespace beeloop::firmware
