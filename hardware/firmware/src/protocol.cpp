#include "beeloop/firmware/protocol.hpp"

#include <cstring>

namespace beeloop::firmware {

void PutU16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void PutU32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void PutU64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t GetU16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (static_cast<unsigned>(p[1]) << 8));
}
std::uint32_t GetU32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t GetU64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

void EncodeIdentify(const IdentifyPayload& in, std::uint8_t* out) {
  out[0] = in.firmware_major;
  out[1] = in.firmware_minor;
  out[2] = in.firmware_patch;
  out[3] = in.chip_status;
  PutU16(out + 4, in.probe_sum_abs_change_codes);
  PutU16(out + 6, in.array_rows);
  PutU16(out + 8, in.array_cols);
  PutU16(out + 10, in.link_baud_hundreds);
  std::memcpy(out + 12, in.board, sizeof in.board);
}

bool DecodeIdentify(const std::uint8_t* p, std::size_t n, IdentifyPayload* out) {
  if (n != IdentifyPayload::kBytes) return false;
  out->firmware_major = p[0];
  out->firmware_minor = p[1];
  out->firmware_patch = p[2];
  out->chip_status = p[3];
  out->probe_sum_abs_change_codes = GetU16(p + 4);
  out->array_rows = GetU16(p + 6);
  out->array_cols = GetU16(p + 8);
  out->link_baud_hundreds = GetU16(p + 10);
  std::memcpy(out->board, p + 12, sizeof out->board);
  out->board[sizeof out->board - 1] = '\0';
  return true;
}

const char* ToString(ClockSource source) {
  switch (source) {
    case ClockSource::kUnknown:
      return "unknown";
    case ClockSource::kInternal:
      return "internal oscillator";
    case ClockSource::kExternal:
      return "external clock";
    case ClockSource::kInternalNoPll:
      return "internal oscillator without PLL";
  }
  return "unknown";
}

void EncodeStatus(const StatusPayload& in, std::uint8_t* out) {
  const std::uint32_t words[] = {in.serial_overruns,   in.serial_line_errors, in.serial_rx_dropped,
                                 in.serial_tx_dropped, in.adc_timeouts,       in.messages_rejected,
                                 in.stack_used_bytes,  in.stack_size_bytes,   in.core_clock_hz};
  for (std::size_t i = 0; i < sizeof words / sizeof words[0]; ++i) PutU32(out + 4 * i, words[i]);
  out[36] = static_cast<std::uint8_t>(in.clock_source);
  out[37] = in.clock_flags;
  PutU16(out + 38, in.reserved);
}

bool DecodeStatus(const std::uint8_t* p, std::size_t n, StatusPayload* out) {
  if (n != StatusPayload::kBytes ||
      p[36] > static_cast<std::uint8_t>(ClockSource::kInternalNoPll)) {
    return false;
  }
  std::uint32_t* words[] = {
      &out->serial_overruns,   &out->serial_line_errors, &out->serial_rx_dropped,
      &out->serial_tx_dropped, &out->adc_timeouts,       &out->messages_rejected,
      &out->stack_used_bytes,  &out->stack_size_bytes,   &out->core_clock_hz};
  for (std::size_t i = 0; i < sizeof words / sizeof words[0]; ++i) *words[i] = GetU32(p + 4 * i);
  out->clock_source = static_cast<ClockSource>(p[36]);
  out->clock_flags = p[37];
  out->reserved = GetU16(p + 38);
  return true;
}

void EncodeFlowConfig(const FlowConfigPayload& in, std::uint8_t* out) {
  out[0] = static_cast<std::uint8_t>(in.flow.algorithm);
  out[1] = in.flow.shift_px;
  out[2] = in.flow.border_px;
  out[3] = in.flow.window_px;
  PutU32(out + 4, in.flow.min_eigenvalue_q16);
  PutU32(out + 8, in.flow.focal_ratio_q16);
  PutU16(out + 12, in.frame_every);
  PutU16(out + 14, in.flags);
}

bool DecodeFlowConfig(const std::uint8_t* p, std::size_t n, FlowConfigPayload* out) {
  if (n != FlowConfigPayload::kBytes) return false;
  out->flow.algorithm = static_cast<FlowAlgorithmId>(p[0]);
  out->flow.shift_px = p[1];
  out->flow.border_px = p[2];
  out->flow.window_px = p[3];
  out->flow.min_eigenvalue_q16 = GetU32(p + 4);
  out->flow.focal_ratio_q16 = GetU32(p + 8);
  out->frame_every = GetU16(p + 12);
  out->flags = GetU16(p + 14);
  return true;
}

void EncodeFlow(const FlowPayload& in, std::uint8_t* out) {
  PutU16(out, in.request_sequence);
  out[2] = static_cast<std::uint8_t>(in.algorithm);
  out[3] = in.flags;
  PutU32(out + 4, in.frame_index);
  PutU32(out + 8, static_cast<std::uint32_t>(in.dx_q16));
  PutU32(out + 12, static_cast<std::uint32_t>(in.dy_q16));
  PutU32(out + 16, static_cast<std::uint32_t>(in.rotation_dx_q16));
  PutU32(out + 20, static_cast<std::uint32_t>(in.rotation_dy_q16));
  PutU32(out + 24, in.valid_pixels);
  PutU16(out + 28, in.confidence_q16);
  PutU16(out + 30, in.previous_request_sequence);
  PutU32(out + 32, in.compute_us);
  PutU32(out + 36, in.cycles);
}

bool DecodeFlow(const std::uint8_t* p, std::size_t n, FlowPayload* out) {
  if (n != FlowPayload::kBytes || p[2] > static_cast<std::uint8_t>(FlowAlgorithmId::kLucasKanade)) {
    return false;
  }
  out->request_sequence = GetU16(p);
  out->algorithm = static_cast<FlowAlgorithmId>(p[2]);
  out->flags = p[3];
  out->frame_index = GetU32(p + 4);
  out->dx_q16 = static_cast<std::int32_t>(GetU32(p + 8));
  out->dy_q16 = static_cast<std::int32_t>(GetU32(p + 12));
  out->rotation_dx_q16 = static_cast<std::int32_t>(GetU32(p + 16));
  out->rotation_dy_q16 = static_cast<std::int32_t>(GetU32(p + 20));
  out->valid_pixels = GetU32(p + 24);
  out->confidence_q16 = GetU16(p + 28);
  out->previous_request_sequence = GetU16(p + 30);
  out->compute_us = GetU32(p + 32);
  out->cycles = GetU32(p + 36);
  return true;
}

void PutF32(std::uint8_t* p, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  PutU32(p, bits);
}
float GetF32(const std::uint8_t* p) {
  const std::uint32_t bits = GetU32(p);
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

void EncodeCommand(const CommandPayload& in, std::uint8_t* out) {
  PutU16(out, in.request_sequence);
  out[2] = in.flags;
  out[3] = in.reserved;
  PutF32(out + 4, in.thrust_N);
  PutF32(out + 8, in.torque_Nm);
  for (int i = 0; i < 6; ++i) PutF32(out + 12 + 4 * i, in.estimate[i]);
  PutU32(out + 36, in.cycles);
  PutU32(out + 40, in.compute_us);
}

bool DecodeCommand(const std::uint8_t* p, std::size_t n, CommandPayload* out) {
  if (n != CommandPayload::kBytes) return false;
  out->request_sequence = GetU16(p);
  out->flags = p[2];
  out->reserved = p[3];
  out->thrust_N = GetF32(p + 4);
  out->torque_Nm = GetF32(p + 8);
  for (int i = 0; i < 6; ++i) out->estimate[i] = GetF32(p + 12 + 4 * i);
  out->cycles = GetU32(p + 36);
  out->compute_us = GetU32(p + 40);
  return true;
}

std::size_t EncodeSetMode(const SetModePayload& in, std::uint8_t* out) {
  out[0] = in.bin_rows;
  out[1] = in.bin_cols;
  PutU16(out + 2, in.first_row);
  PutU16(out + 4, in.first_col);
  PutU16(out + 6, in.rows);
  PutU16(out + 8, in.cols);
  const std::uint8_t count =
      in.bias_count > SetModePayload::kMaxBiases ? SetModePayload::kMaxBiases : in.bias_count;
  out[10] = count;
  out[11] = in.reserved;
  for (std::uint8_t i = 0; i < count; ++i) {
    out[SetModePayload::kFixedBytes + 2 * i] = in.bias_address[i];
    out[SetModePayload::kFixedBytes + 2 * i + 1] = in.bias_value[i];
  }
  return SetModePayload::kFixedBytes + 2u * count;
}

bool DecodeSetMode(const std::uint8_t* p, std::size_t n, SetModePayload* out) {
  if (n < SetModePayload::kFixedBytes) return false;
  const std::uint8_t count = p[10];
  if (count > SetModePayload::kMaxBiases || n != SetModePayload::kFixedBytes + 2u * count) {
    return false;
  }
  out->bin_rows = p[0];
  out->bin_cols = p[1];
  out->first_row = GetU16(p + 2);
  out->first_col = GetU16(p + 4);
  out->rows = GetU16(p + 6);
  out->cols = GetU16(p + 8);
  out->bias_count = count;
  out->reserved = p[11];
  for (std::uint8_t i = 0; i < count; ++i) {
    out->bias_address[i] = p[SetModePayload::kFixedBytes + 2 * i];
    out->bias_value[i] = p[SetModePayload::kFixedBytes + 2 * i + 1];
  }
  return true;
}

void EncodeFrameInfo(const FrameInfo& in, std::uint8_t* out) {
  PutU16(out, in.rows);
  PutU16(out + 2, in.cols);
  out[4] = in.bin_rows;
  out[5] = in.bin_cols;
  PutU16(out + 6, in.request_sequence);
  PutU32(out + 8, in.frame_index);
  PutU32(out + 12, in.readout_us);
}

bool DecodeFrameInfo(const std::uint8_t* p, std::size_t n, FrameInfo* out) {
  if (n < FrameInfo::kBytes) return false;
  out->rows = GetU16(p);
  out->cols = GetU16(p + 2);
  out->bin_rows = p[4];
  out->bin_cols = p[5];
  out->request_sequence = GetU16(p + 6);
  out->frame_index = GetU32(p + 8);
  out->readout_us = GetU32(p + 12);
  return n == FrameInfo::kBytes + static_cast<std::size_t>(out->rows) * out->cols;
}

namespace {

/// Table for the reflected IEEE polynomial, built at compile time.
struct CrcTable {
  std::uint32_t entry[256];
  constexpr CrcTable() : entry() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      entry[i] = c;
    }
  }
};
constexpr CrcTable kCrcTable;

}  // namespace

std::uint32_t Crc32Update(std::uint32_t state, const std::uint8_t* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    state = kCrcTable.entry[(state ^ data[i]) & 0xFFu] ^ (state >> 8);
  }
  return state;
}

// --- MessageWriter -----------------------------------------------------------

void MessageWriter::FlushBlock() {
  block_[0] = static_cast<std::uint8_t>(block_length_);
  sink_.Write(block_, block_length_);
  block_length_ = 1;
}

void MessageWriter::PutRaw(std::uint8_t byte) {
  if (byte == 0) {
    FlushBlock();  // the code byte says where this zero was
    return;
  }
  block_[block_length_++] = byte;
  if (block_length_ == 255) FlushBlock();  // code 0xFF: 254 bytes, no zero
}

void MessageWriter::Begin(MessageType type, std::uint16_t sequence, std::uint32_t payload_length,
                          std::uint64_t timestamp_us) {
  static constexpr std::uint8_t kDelimiter = 0;
  sink_.Write(&kDelimiter, 1);  // ends any garbage the receiver holds
  block_length_ = 1;
  crc_ = kCrc32Init;
  expected_payload_ = payload_length;
  payload_put_ = 0;
  std::uint8_t header[kHeaderBytes];
  header[0] = kProtocolVersion;
  header[1] = static_cast<std::uint8_t>(type);
  PutU16(header + 2, sequence);
  PutU32(header + 4, payload_length);
  PutU64(header + 8, timestamp_us);
  crc_ = Crc32Update(crc_, header, kHeaderBytes);
  for (std::uint8_t b : header) PutRaw(b);
}

void MessageWriter::Put(const std::uint8_t* data, std::size_t n) {
  crc_ = Crc32Update(crc_, data, n);
  payload_put_ += static_cast<std::uint32_t>(n);
  for (std::size_t i = 0; i < n; ++i) PutRaw(data[i]);
}

bool MessageWriter::End() {
  const bool complete = payload_put_ == expected_payload_;
  std::uint8_t crc[kCrcBytes];
  PutU32(crc, complete ? Crc32Final(crc_) : ~Crc32Final(crc_));
  for (std::uint8_t b : crc) PutRaw(b);
  FlushBlock();
  static constexpr std::uint8_t kDelimiter = 0;
  sink_.Write(&kDelimiter, 1);
  return complete;
}

// --- COBS decode and the parser ----------------------------------------------

long CobsDecodeInPlace(std::uint8_t* data, std::size_t n) {
  std::size_t read = 0, write = 0;
  while (read < n) {
    const std::uint8_t code = data[read++];
    if (code == 0 || read + code - 1 > n) return -1;
    for (std::uint8_t i = 1; i < code; ++i) {
      if (data[read] == 0) return -1;
      data[write++] = data[read++];
    }
    if (code != 0xFF && read < n) data[write++] = 0;
  }
  return static_cast<long>(write);
}

const char* ToString(ParseError error) {
  switch (error) {
    case ParseError::kNone:
      return "none";
    case ParseError::kOverflow:
      return "message longer than the buffer";
    case ParseError::kCobs:
      return "invalid COBS stuffing";
    case ParseError::kTooShort:
      return "message shorter than header and CRC";
    case ParseError::kCrc:
      return "CRC mismatch";
    case ParseError::kVersion:
      return "unknown protocol version";
    case ParseError::kLength:
      return "length field disagrees with the bytes received";
  }
  return "unknown";
}

MessageParser::Event MessageParser::Fail(ParseError error) {
  last_error_ = error;
  ++counters_.errors;
  switch (error) {
    case ParseError::kOverflow:
      ++counters_.overflow;
      break;
    case ParseError::kCobs:
      ++counters_.cobs;
      break;
    case ParseError::kTooShort:
      ++counters_.too_short;
      break;
    case ParseError::kCrc:
      ++counters_.crc;
      break;
    case ParseError::kVersion:
      ++counters_.version;
      break;
    case ParseError::kLength:
      ++counters_.length;
      break;
    case ParseError::kNone:
      break;
  }
  return Event::kError;
}

MessageParser::Event MessageParser::Complete() {
  const long decoded = CobsDecodeInPlace(buffer_, length_);
  last_error_bytes_ = length_;  // kept only if this message fails
  length_ = 0;
  if (decoded < 0) return Fail(ParseError::kCobs);
  const auto n = static_cast<std::size_t>(decoded);
  if (n < kHeaderBytes + kCrcBytes) return Fail(ParseError::kTooShort);
  const std::uint32_t crc = GetU32(buffer_ + n - kCrcBytes);
  if (Crc32(buffer_, n - kCrcBytes) != crc) return Fail(ParseError::kCrc);
  if (buffer_[0] != kProtocolVersion) {
    foreign_version_ = buffer_[0];
    return Fail(ParseError::kVersion);
  }
  Header h;
  h.version = buffer_[0];
  h.type = static_cast<MessageType>(buffer_[1]);
  h.sequence = GetU16(buffer_ + 2);
  h.payload_length = GetU32(buffer_ + 4);
  h.timestamp_us = GetU64(buffer_ + 8);
  if (h.payload_length != n - kHeaderBytes - kCrcBytes) return Fail(ParseError::kLength);
  header_ = h;
  last_error_ = ParseError::kNone;
  ++counters_.messages;
  return Event::kMessage;
}

MessageParser::Event MessageParser::Push(std::uint8_t byte) {
  if (byte == 0) {
    if (discarding_) {
      discarding_ = false;
      return Event::kNone;
    }
    if (length_ == 0) return Event::kNone;  // an empty message: two delimiters in a row
    return Complete();
  }
  if (discarding_) return Event::kNone;
  if (length_ == capacity_) {
    discarding_ = true;
    length_ = 0;
    last_error_bytes_ = capacity_;
    return Fail(ParseError::kOverflow);
  }
  buffer_[length_++] = byte;
  return Event::kNone;
}

}  // namespace beeloop::firmware
