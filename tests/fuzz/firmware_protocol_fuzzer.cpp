// libFuzzer target: the bridge board's byte-at-a-time protocol parser
// (MessageParser, COBS + header + CRC-32; hardware/firmware/src/protocol.cpp)
// and the payload decoders the firmware and the host apply to what it delivers.
//
// The input is the byte stream off the wire. It is fed to a parser with the
// host's buffer (the largest frame) and to one with a buffer of a command's
// size (the firmware's), so that both the message path and the overflow path
// run. The parser has no error exceptions (freestanding code): errors are
// events and counters. Findings: a crash or sanitizer report (the buffers are
// exactly their capacity, so ASan sees one byte past them), counters that
// disagree with the events, a delivered message whose length field is not
// what was received, and a delivered message that does not come back through
// MessageWriter and a fresh parser as the same message.

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "fuzz_support.hpp"

namespace fw = beeloop::firmware;

namespace {

class VectorSink final : public fw::ByteSink {
 public:
  void Write(const std::uint8_t* data, std::size_t n) override {
    bytes.insert(bytes.end(), data, data + n);
  }
  std::vector<std::uint8_t> bytes;
};

// The payload decoders must never read past `n`; ASan checks that on a copy of exactly n bytes.
void DecodePayload(const fw::Header& h, const std::uint8_t* payload) {
  const std::unique_ptr<std::uint8_t[]> copy(new std::uint8_t[h.payload_length]);
  std::copy_n(payload, h.payload_length, copy.get());
  switch (h.type) {
    case fw::MessageType::kIdentify: {
      fw::IdentifyPayload id;
      (void)fw::DecodeIdentify(copy.get(), h.payload_length, &id);
      break;
    }
    case fw::MessageType::kSetMode: {
      fw::SetModePayload mode;
      if (fw::DecodeSetMode(copy.get(), h.payload_length, &mode)) {
        if (mode.bias_count > fw::SetModePayload::kMaxBiases) {
          beeloop::fuzz::Finding("DecodeSetMode accepted " + std::to_string(mode.bias_count) +
                                 " biases");
        }
        (void)fw::ToChipMode(mode);
      }
      break;
    }
    case fw::MessageType::kFrame: {
      fw::FrameInfo info;
      if (fw::DecodeFrameInfo(copy.get(), h.payload_length, &info) &&
          h.payload_length != fw::FrameInfo::kBytes + std::size_t{info.rows} * info.cols) {
        beeloop::fuzz::Finding("DecodeFrameInfo accepted a frame of the wrong size");
      }
      break;
    }
    default:
      break;
  }
}

// Writes the message again and parses it with a fresh parser: it must come back unchanged.
void CheckRoundTrip(const fw::Header& h, const std::uint8_t* payload) {
  VectorSink sink;
  fw::MessageWriter writer(sink);
  writer.Begin(h.type, h.sequence, h.payload_length, h.timestamp_us);
  writer.Put(payload, h.payload_length);
  if (!writer.End()) beeloop::fuzz::Finding("MessageWriter refused a payload of the given length");
  const std::size_t capacity = fw::MessageParser::EncodedCapacity(h.payload_length);
  const std::unique_ptr<std::uint8_t[]> buffer(new std::uint8_t[capacity]);
  fw::MessageParser parser(buffer.get(), capacity);
  int messages = 0;
  for (const std::uint8_t byte : sink.bytes) {
    const auto event = parser.Push(byte);
    if (event == fw::MessageParser::Event::kError) {
      beeloop::fuzz::Finding(std::string("a re-encoded message fails to parse: ") +
                             fw::ToString(parser.last_error()));
    }
    if (event != fw::MessageParser::Event::kMessage) continue;
    ++messages;
    const fw::Header& g = parser.header();
    if (g.type != h.type || g.sequence != h.sequence || g.payload_length != h.payload_length ||
        g.timestamp_us != h.timestamp_us ||
        !std::equal(payload, payload + h.payload_length, parser.payload())) {
      beeloop::fuzz::Finding("a re-encoded message parses as another message");
    }
  }
  if (messages != 1)
    beeloop::fuzz::Finding("a re-encoded message parses as " + std::to_string(messages) +
                           " messages");
}

void Feed(const std::uint8_t* data, std::size_t size, std::size_t max_payload) {
  const std::size_t capacity = fw::MessageParser::EncodedCapacity(max_payload);
  const std::unique_ptr<std::uint8_t[]> buffer(new std::uint8_t[capacity]);
  fw::MessageParser parser(buffer.get(), capacity);
  std::uint64_t messages = 0, errors = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const auto event = parser.Push(data[i]);
    if (event == fw::MessageParser::Event::kError) {
      ++errors;
      if (parser.last_error() == fw::ParseError::kNone) {
        beeloop::fuzz::Finding("an error event with last_error() kNone");
      }
    }
    if (event != fw::MessageParser::Event::kMessage) continue;
    ++messages;
    const fw::Header& h = parser.header();
    if (h.version != fw::kProtocolVersion) {
      beeloop::fuzz::Finding("a message of protocol version " + std::to_string(h.version));
    }
    if (h.payload_length > capacity - fw::kHeaderBytes - fw::kCrcBytes) {
      beeloop::fuzz::Finding("a payload of " + std::to_string(h.payload_length) +
                             " bytes delivered from a buffer of " + std::to_string(capacity));
    }
    DecodePayload(h, parser.payload());
    CheckRoundTrip(h, parser.payload());
  }
  const fw::ParserCounters& c = parser.counters();
  if (c.messages != messages || c.errors != errors ||
      c.errors != c.overflow + c.cobs + c.too_short + c.crc + c.version + c.length) {
    beeloop::fuzz::Finding("parser counters disagree with its events");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Feed(data, size, fw::kMaxPayloadBytes);    // the host's receive buffer
  Feed(data, size, fw::kMaxCommandPayload);  // the firmware's
  return 0;
}
