#pragma once
/// The byte protocol between the FireflySmall bridge board and the host
/// (docs/hardware.md has the byte tables). One message on the wire:
///
///   0x00  COBS( header | payload | crc32 )  0x00
///
/// COBS (consistent overhead byte stuffing) leaves no 0x00 inside a message,
/// so 0x00 delimits messages and a receiver resynchronises at the next 0x00
/// after any garbage. The leading 0x00 ends whatever garbage came before.
///
/// Header, 16 bytes, little-endian:
///   0  u8   protocol version (kProtocolVersion)
///   1  u8   message type (MessageType)
///   2  u16  sequence number, +1 per message sent by that side (wraps)
///   4  u32  payload length in bytes
///   8  u64  sender's clock in microseconds: for kFrame, when read-out began
/// then the payload, then the CRC-32 (IEEE 802.3, reflected, as zlib's
/// crc32) of header and payload, little-endian.
///
/// Portable and freestanding (no exceptions, no heap): compiled into the
/// microcontroller firmware and into the host driver.

#include <cstddef>
#include <cstdint>

#include "beeloop/firmware/fixed_flow.hpp"
#include "beeloop/firmware/hover_law.hpp"

namespace beeloop::firmware {

inline constexpr std::uint8_t kProtocolVersion = 1;

/// The serial link's rate, agreed in this one place: the board's UART runs at
/// it (board/stm32f4), the host opens its port at it by default
/// (`sensor.baud`), and the board reports the rate it runs at in kIdentify,
/// which the host checks against its own.
#define BEELOOP_LINK_BAUD 2000000
inline constexpr std::uint32_t kLinkBaud = BEELOOP_LINK_BAUD;
inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::size_t kCrcBytes = 4;
/// Largest payload either side sends: a full 128 x 256 frame and its frame header.
inline constexpr std::uint32_t kMaxPayloadBytes = 128 * 256 + 32;

enum class MessageType : std::uint8_t {
  // Host -> board.
  kHello = 0x01,        ///< empty; answered by kIdentify
  kSetMode = 0x02,      ///< SetModePayload; answered by kAck
  kStartStream = 0x03,  ///< u32 frame period in us (0: as fast as the chip reads); kAck
  kStopStream = 0x04,   ///< empty; kAck
  kCapture = 0x05,      ///< empty: read one frame now; answered by kFrame
  kGetStatus = 0x06,    ///< empty; answered by kStatus (firmware 0.2 on; older answer kError)
  /// FlowConfigPayload: the flow the board computes from here on (firmware
  /// 0.3 on); kAck, or kError kBadPayload naming what was refused.
  kSetFlow = 0x07,
  /// Co-processor flow: FrameInfo then rows x cols pixels of a frame from the
  /// host; answered by kFlow against the previous such frame.
  kFlowFrame = 0x08,
  /// HoverLawConfig: the hover law's K, limits and flow gains (firmware 0.3
  /// on); zeroes its estimate; kAck, or kError kBadPayload naming what was refused.
  kSetControl = 0x09,
  /// HoverLawInput: one tick's flow and attitude; answered by kCommand.
  kControlStep = 0x0A,
  // Board -> host.
  kIdentify = 0x81,  ///< IdentifyPayload
  kAck = 0x82,       ///< u8 type acknowledged, u8 ChipStatus
  kStatus = 0x83,    ///< StatusPayload: the board's health since power-up
  kFrame = 0x90,     ///< FrameInfo then rows x cols pixels, row-major, upright
  kFlow = 0x91,      ///< FlowPayload: the flow of a frame the board read, or the host sent
  kCommand = 0x92,   ///< CommandPayload: the hover law's answer to a kControlStep
  kError = 0xEE,     ///< u8 ErrorCode, u8 type that caused it, then text (no terminator)
};

enum class ErrorCode : std::uint8_t {
  kUnknownType = 1,
  kBadPayload = 2,
  kChip = 3,  ///< the chip layer failed; the text names the ChipStatus
};

/// kIdentify payload, 28 bytes.
struct IdentifyPayload {
  static constexpr std::size_t kBytes = 28;
  std::uint8_t firmware_major = 0;
  std::uint8_t firmware_minor = 0;
  std::uint8_t firmware_patch = 0;
  std::uint8_t chip_status = 0;  ///< ChipStatus of the probe at power-up
  std::uint16_t probe_sum_abs_change_codes = 0;
  std::uint16_t array_rows = 0;
  std::uint16_t array_cols = 0;
  /// The board's UART rate / 100 (2 Mbaud: 20000); 0 when the board has no
  /// UART rate to report (a USB CDC link) or predates the field.
  std::uint16_t link_baud_hundreds = 0;
  char board[16] = {};  ///< board name, NUL-padded
};

/// The clock the board's core runs from (StatusPayload::clock_source).
enum class ClockSource : std::uint8_t {
  kUnknown = 0,   ///< the board does not say (an emulator, a port without one)
  kInternal = 1,  ///< the internal RC oscillator (the STM32's HSI), through the PLL
  kExternal = 2,  ///< the external clock (the ST-LINK's 8 MHz MCO, HSE bypass), through the PLL
  kInternalNoPll = 3,  ///< the internal oscillator alone: the PLL did not lock
};
[[nodiscard]] const char* ToString(ClockSource source);

/// StatusPayload::clock_flags.
inline constexpr std::uint8_t kClockExternalFailed =
    1;                                                 ///< the external clock was tried, not ready
inline constexpr std::uint8_t kClockPllFailed = 2;     ///< the PLL did not lock in its bound
inline constexpr std::uint8_t kClockSwitchFailed = 4;  ///< SYSCLK did not switch in its bound

/// kStatus payload, 40 bytes: what went wrong below the messages since
/// power-up, for `beeloop-hardware probe` and the link's health.
struct StatusPayload {
  static constexpr std::size_t kBytes = 40;
  static constexpr std::uint32_t kUnknown = 0xFFFFFFFFu;  ///< a counter the board does not keep
  std::uint32_t serial_overruns = kUnknown;               ///< bytes the UART lost (its ORE flag)
  std::uint32_t serial_line_errors = kUnknown;  ///< bytes received with a framing or noise error
  std::uint32_t serial_rx_dropped = kUnknown;   ///< bytes the receive ring had no room for
  std::uint32_t serial_tx_dropped = kUnknown;   ///< bytes dropped when the UART stopped sending
  std::uint32_t adc_timeouts = kUnknown;        ///< pixel conversions that did not finish in time
  std::uint32_t messages_rejected = 0;  ///< host messages the parser refused (CRC, framing, ...)
  std::uint32_t stack_used_bytes = kUnknown;  ///< high-water mark of the painted stack
  std::uint32_t stack_size_bytes = kUnknown;  ///< the stack's room
  std::uint32_t core_clock_hz = 0;            ///< SYSCLK; 0: not reported
  ClockSource clock_source = ClockSource::kUnknown;
  std::uint8_t clock_flags = 0;  ///< kClock*Failed bits
  std::uint16_t reserved = 0;
};

/// kSetMode payload: 12 bytes, then bias_count (address, value) pairs written
/// after the mode (vaulted registers through the vault).
struct SetModePayload {
  static constexpr std::size_t kFixedBytes = 12;
  static constexpr std::uint8_t kMaxBiases = 16;
  std::uint8_t bin_rows = 1;
  std::uint8_t bin_cols = 1;
  std::uint16_t first_row = 0;
  std::uint16_t first_col = 0;
  std::uint16_t rows = 0;
  std::uint16_t cols = 0;
  std::uint8_t bias_count = 0;
  std::uint8_t reserved = 0;
  std::uint8_t bias_address[kMaxBiases] = {};
  std::uint8_t bias_value[kMaxBiases] = {};
};

/// Start of a kFrame payload, 16 bytes; the pixels follow.
struct FrameInfo {
  static constexpr std::size_t kBytes = 16;
  std::uint16_t rows = 0;  ///< output rows (superpixels)
  std::uint16_t cols = 0;
  std::uint8_t bin_rows = 1;
  std::uint8_t bin_cols = 1;
  /// Sequence number of the kCapture that asked for this frame (kStreamed when streamed),
  /// so that a host never takes a late answer to an earlier request for this one.
  std::uint16_t request_sequence = kStreamed;
  std::uint32_t frame_index = 0;  ///< frames read since power-up
  static constexpr std::uint16_t kStreamed = 0xFFFF;
  std::uint32_t readout_us = 0;  ///< duration of the read-out
};

/// The largest frame the host may send in kFlowFrame: 128 x 128 pixels. The
/// board's receive buffer holds it; the chip's own frames, read on the board,
/// may be the whole 128 x 256 array.
inline constexpr std::uint32_t kMaxFlowFramePixels = 128 * 128;

/// kSetFlow payload, 16 bytes.
struct FlowConfigPayload {
  static constexpr std::size_t kBytes = 16;
  FlowConfig flow;  ///< algorithm kNone: the board computes no flow (frames only)
  /// On-board flow: a kFrame goes with every Nth frame's kFlow (1: every
  /// frame, for recording; 0: none). Co-processor frames ignore it.
  std::uint16_t frame_every = 1;
  std::uint16_t flags = 0;  ///< kFlowOnBoard
};

/// FlowConfigPayload::flags: compute the flow of the frames the board reads
/// from the chip (on board). Without it only kFlowFrame frames get a flow,
/// and the chip's frames go to the host as they would with no flow set.
inline constexpr std::uint16_t kFlowOnBoard = 1;

/// FlowPayload::flags.
inline constexpr std::uint8_t kFlowRotationKnown = 1;  ///< rotation_*_q16 hold the response
/// No previous frame to take the flow from (the first after SetFlow, a change of
/// geometry, or of source between chip and host): zero flow, zero confidence.
inline constexpr std::uint8_t kFlowNoPrevious = 2;
inline constexpr std::uint8_t kFlowFrameFollows = 4;  ///< on-board: this frame's kFrame follows
/// `cycles` counts instructions, not core cycles (a board under QEMU -icount).
inline constexpr std::uint8_t kFlowCountsInstructions = 8;

/// kFlow payload, 40 bytes: the host's flow::FlowResult in the Q formats of
/// fixed_flow.hpp, and what it cost the board.
struct FlowPayload {
  static constexpr std::size_t kBytes = 40;
  static constexpr std::uint32_t kUnknown = 0xFFFFFFFFu;
  /// The kCapture or kFlowFrame this answers; FrameInfo::kStreamed for a streamed frame.
  std::uint16_t request_sequence = 0xFFFF;
  FlowAlgorithmId algorithm = FlowAlgorithmId::kNone;
  std::uint8_t flags = 0;
  std::uint32_t frame_index = 0;  ///< the chip frame's FrameInfo::frame_index, or host frames taken
  std::int32_t dx_q16 = 0;
  std::int32_t dy_q16 = 0;
  std::int32_t rotation_dx_q16 = 0;
  std::int32_t rotation_dy_q16 = 0;
  std::uint32_t valid_pixels = 0;
  std::uint16_t confidence_q16 = 0;
  /// The request the previous frame came in (its kFlowFrame's or kCapture's
  /// sequence, kStreamed when streamed): the flow spans from that frame to this
  /// one, so the host takes the interval between the two even when frames or
  /// answers went missing in between. Meaningless with kFlowNoPrevious.
  std::uint16_t previous_request_sequence = 0xFFFF;
  std::uint32_t compute_us = 0;     ///< the flow's time on the board's clock
  std::uint32_t cycles = kUnknown;  ///< the flow's core cycles (instructions under QEMU -icount)
};

/// CommandPayload::flags.
inline constexpr std::uint8_t kCommandThrustSaturated = 1;
inline constexpr std::uint8_t kCommandTorqueSaturated = 2;
inline constexpr std::uint8_t kCommandCountsInstructions = 4;  ///< as kFlowCountsInstructions

/// kCommand payload, 44 bytes: the hover law's command and estimate, and what
/// the step cost the board.
struct CommandPayload {
  static constexpr std::size_t kBytes = 44;
  std::uint16_t request_sequence = 0;  ///< the kControlStep this answers
  std::uint8_t flags = 0;              ///< kCommand*Saturated
  std::uint8_t reserved = 0;
  float thrust_N = 0;
  float torque_Nm = 0;
  float estimate[6] = {};                        ///< [x, x', y, y', psi, psi'], body axes
  std::uint32_t cycles = FlowPayload::kUnknown;  ///< the step's core cycles
  std::uint32_t compute_us = 0;
};

struct Header {
  std::uint8_t version = kProtocolVersion;
  MessageType type = MessageType::kHello;
  std::uint16_t sequence = 0;
  std::uint32_t payload_length = 0;
  std::uint64_t timestamp_us = 0;
};

// Little-endian field access.
void PutU16(std::uint8_t* p, std::uint16_t v);
void PutU32(std::uint8_t* p, std::uint32_t v);
void PutU64(std::uint8_t* p, std::uint64_t v);
[[nodiscard]] std::uint16_t GetU16(const std::uint8_t* p);
[[nodiscard]] std::uint32_t GetU32(const std::uint8_t* p);
[[nodiscard]] std::uint64_t GetU64(const std::uint8_t* p);
/// IEEE-754 single precision, its bits little-endian.
void PutF32(std::uint8_t* p, float v);
[[nodiscard]] float GetF32(const std::uint8_t* p);

void EncodeIdentify(const IdentifyPayload& in, std::uint8_t* out);
[[nodiscard]] bool DecodeIdentify(const std::uint8_t* p, std::size_t n, IdentifyPayload* out);
/// Returns the bytes written (kFixedBytes + 2 * bias_count).
std::size_t EncodeSetMode(const SetModePayload& in, std::uint8_t* out);
[[nodiscard]] bool DecodeSetMode(const std::uint8_t* p, std::size_t n, SetModePayload* out);
void EncodeStatus(const StatusPayload& in, std::uint8_t* out);
[[nodiscard]] bool DecodeStatus(const std::uint8_t* p, std::size_t n, StatusPayload* out);
void EncodeFlowConfig(const FlowConfigPayload& in, std::uint8_t* out);
/// Decodes the bytes; the values are checked by ValidateFlowConfig.
[[nodiscard]] bool DecodeFlowConfig(const std::uint8_t* p, std::size_t n, FlowConfigPayload* out);
void EncodeFlow(const FlowPayload& in, std::uint8_t* out);
[[nodiscard]] bool DecodeFlow(const std::uint8_t* p, std::size_t n, FlowPayload* out);
void EncodeCommand(const CommandPayload& in, std::uint8_t* out);
[[nodiscard]] bool DecodeCommand(const std::uint8_t* p, std::size_t n, CommandPayload* out);
void EncodeFrameInfo(const FrameInfo& in, std::uint8_t* out);
[[nodiscard]] bool DecodeFrameInfo(const std::uint8_t* p, std::size_t n, FrameInfo* out);

/// CRC-32 (IEEE, reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF).
/// Incremental: Crc32Update(Crc32Update(kCrc32Init, a), b) then Crc32Final.
inline constexpr std::uint32_t kCrc32Init = 0xFFFFFFFFu;
[[nodiscard]] std::uint32_t Crc32Update(std::uint32_t state, const std::uint8_t* data,
                                        std::size_t n);
[[nodiscard]] inline std::uint32_t Crc32Final(std::uint32_t state) { return state ^ 0xFFFFFFFFu; }
[[nodiscard]] inline std::uint32_t Crc32(const std::uint8_t* data, std::size_t n) {
  return Crc32Final(Crc32Update(kCrc32Init, data, n));
}

/// Where the encoder's bytes go: a UART, a USB endpoint, a pty, a buffer.
class ByteSink {
 public:
  ByteSink() = default;
  ByteSink(const ByteSink&) = delete;
  ByteSink& operator=(const ByteSink&) = delete;
  virtual void Write(const std::uint8_t* data, std::size_t n) = 0;

 protected:
  ~ByteSink() = default;
};

/// Streams one message at a time into a sink, COBS-encoding on the fly with
/// a 255-byte block buffer, so a 32 KiB frame needs no second copy.
///   writer.Begin(type, seq, length, t_us); writer.Put(...)...; writer.End();
class MessageWriter {
 public:
  explicit MessageWriter(ByteSink& sink) : sink_(sink) {}
  void Begin(MessageType type, std::uint16_t sequence, std::uint32_t payload_length,
             std::uint64_t timestamp_us);
  void Put(const std::uint8_t* data, std::size_t n);
  /// Appends the CRC and the delimiter. Returns false if the payload put did
  /// not match the length given to Begin (the message is then sent with a bad
  /// CRC so that no receiver takes it).
  bool End();

 private:
  void PutRaw(std::uint8_t byte);
  void FlushBlock();

  ByteSink& sink_;
  std::uint8_t block_[255] = {};
  std::size_t block_length_ = 1;  ///< block_[0] is the code byte
  std::uint32_t crc_ = kCrc32Init;
  std::uint32_t expected_payload_ = 0;
  std::uint32_t payload_put_ = 0;
};

/// Decodes COBS in place: `data` holds n encoded bytes without delimiter.
/// Returns the decoded length, or -1 when the encoding is invalid.
[[nodiscard]] long CobsDecodeInPlace(std::uint8_t* data, std::size_t n);

enum class ParseError : std::uint8_t {
  kNone = 0,
  kOverflow,  ///< more bytes than the buffer before a delimiter: dropped to the next 0x00
  kCobs,      ///< invalid stuffing
  kTooShort,  ///< fewer bytes than a header and a CRC
  kCrc,       ///< checksum mismatch
  kVersion,   ///< another protocol version
  kLength,    ///< payload length field disagrees with the bytes received
};
[[nodiscard]] const char* ToString(ParseError error);

struct ParserCounters {
  std::uint64_t messages = 0;
  std::uint64_t errors = 0;  ///< sum of the kinds below
  std::uint64_t overflow = 0;
  std::uint64_t cobs = 0;
  std::uint64_t too_short = 0;
  std::uint64_t crc = 0;
  std::uint64_t version = 0;
  std::uint64_t length = 0;
};

/// A pure byte-at-a-time parser, separate from any I/O: feed it every byte
/// received; it returns kMessage when one completes and checks out. It never
/// allocates, never blocks, and resynchronises at the next delimiter.
class MessageParser {
 public:
  enum class Event : std::uint8_t { kNone, kMessage, kError };

  /// `buffer` must hold the largest encoded message (EncodedCapacity()).
  MessageParser(std::uint8_t* buffer, std::size_t capacity)
      : buffer_(buffer), capacity_(capacity) {}

  /// Bytes a buffer needs for messages with payloads up to max_payload.
  [[nodiscard]] static constexpr std::size_t EncodedCapacity(std::size_t max_payload) {
    const std::size_t raw = kHeaderBytes + max_payload + kCrcBytes;
    return raw + raw / 254 + 2;
  }

  Event Push(std::uint8_t byte);

  /// Valid after Push returned kMessage, until the next Push.
  [[nodiscard]] const Header& header() const { return header_; }
  [[nodiscard]] const std::uint8_t* payload() const { return buffer_ + kHeaderBytes; }
  [[nodiscard]] ParseError last_error() const { return last_error_; }
  /// Encoded bytes of the message that last failed (the capacity for an overflow), so
  /// that a receiver can tell a corrupted frame from a few stray bytes.
  [[nodiscard]] std::size_t last_error_bytes() const { return last_error_bytes_; }
  /// The version byte of the last message that checked out but spoke another
  /// protocol version (kVersion); 0 when there was none.
  [[nodiscard]] std::uint8_t foreign_version() const { return foreign_version_; }
  [[nodiscard]] const ParserCounters& counters() const { return counters_; }
  /// Forget a partial message (after a reconnect).
  void Reset() {
    length_ = 0;
    discarding_ = false;
  }

 private:
  Event Fail(ParseError error);
  Event Complete();

  std::uint8_t* buffer_;
  std::size_t capacity_;
  std::size_t length_ = 0;
  bool discarding_ = false;
  Header header_{};
  ParseError last_error_ = ParseError::kNone;
  std::size_t last_error_bytes_ = 0;
  std::uint8_t foreign_version_ = 0;
  ParserCounters counters_{};
};

}  // namespace beeloop::firmware
