#include "beeloop/firmware/protocol.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace beeloop::firmware {
namespace {

using ::testing::ElementsAreArray;

class VectorSink final : public ByteSink {
 public:
  void Write(const std::uint8_t* data, std::size_t n) override {
    bytes.insert(bytes.end(), data, data + n);
  }
  std::vector<std::uint8_t> bytes;
};

std::vector<std::uint8_t> Encode(MessageType type, std::uint16_t seq, std::uint64_t t_us,
                                 const std::vector<std::uint8_t>& payload) {
  VectorSink sink;
  MessageWriter writer(sink);
  writer.Begin(type, seq, static_cast<std::uint32_t>(payload.size()), t_us);
  writer.Put(payload.data(), payload.size());
  EXPECT_TRUE(writer.End());
  return sink.bytes;
}

struct Parsed {
  Header header;
  std::vector<std::uint8_t> payload;
};

/// Feeds every byte; collects the messages that complete.
std::vector<Parsed> ParseAll(const std::vector<std::uint8_t>& stream, MessageParser* parser) {
  std::vector<Parsed> out;
  for (std::uint8_t b : stream) {
    if (parser->Push(b) == MessageParser::Event::kMessage) {
      out.push_back({parser->header(),
                     std::vector<std::uint8_t>(
                         parser->payload(), parser->payload() + parser->header().payload_length)});
    }
  }
  return out;
}

std::vector<std::uint8_t> RandomBytes(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::vector<std::uint8_t> v(n);
  for (auto& b : v) b = static_cast<std::uint8_t>(random());
  return v;
}

TEST(Crc32Test, MatchesTheStandardCheckValue) {
  // The CRC-32/ISO-HDLC check value of "123456789" (the catalogue's oracle).
  const char* text = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const std::uint8_t*>(text), 9), 0xCBF43926u);
  // Incremental equals one-shot.
  std::uint32_t s = Crc32Update(kCrc32Init, reinterpret_cast<const std::uint8_t*>(text), 4);
  s = Crc32Update(s, reinterpret_cast<const std::uint8_t*>(text) + 4, 5);
  EXPECT_EQ(Crc32Final(s), 0xCBF43926u);
}

TEST(CobsTest, DecodesTheReferenceVectors) {
  // Encoded forms from Cheshire and Baker's COBS paper (as tabulated in its
  // common references), delimiter stripped.
  struct Case {
    std::vector<std::uint8_t> encoded, decoded;
  };
  std::vector<std::uint8_t> run254(254);
  for (int i = 0; i < 254; ++i) run254[i] = static_cast<std::uint8_t>(i + 1);
  std::vector<std::uint8_t> run254_encoded = {0xFF};
  run254_encoded.insert(run254_encoded.end(), run254.begin(), run254.end());
  const std::vector<Case> cases = {
      {{0x01, 0x01}, {0x00}},
      {{0x01, 0x01, 0x01}, {0x00, 0x00}},
      {{0x03, 0x11, 0x22, 0x02, 0x33}, {0x11, 0x22, 0x00, 0x33}},
      {{0x05, 0x11, 0x22, 0x33, 0x44}, {0x11, 0x22, 0x33, 0x44}},
      {{0x02, 0x11, 0x01, 0x01, 0x01}, {0x11, 0x00, 0x00, 0x00}},
      {run254_encoded, run254},
  };
  for (const Case& c : cases) {
    std::vector<std::uint8_t> buf = c.encoded;
    const long n = CobsDecodeInPlace(buf.data(), buf.size());
    ASSERT_EQ(n, static_cast<long>(c.decoded.size()));
    buf.resize(static_cast<std::size_t>(n));
    EXPECT_THAT(buf, ElementsAreArray(c.decoded));
  }
  std::vector<std::uint8_t> bad = {0x05, 0x11};  // code promises more bytes than follow
  EXPECT_EQ(CobsDecodeInPlace(bad.data(), bad.size()), -1);
  std::vector<std::uint8_t> zero = {0x03, 0x00, 0x11};
  EXPECT_EQ(CobsDecodeInPlace(zero.data(), zero.size()), -1);
}

TEST(MessageWriterTest, WritesDelimitedCobsOfHeaderPayloadAndCrc) {
  const std::vector<std::uint8_t> payload = {0x00, 0x07, 0x00, 0x00, 0xFF};
  const auto wire = Encode(MessageType::kAck, 0x1234, 0x0102030405060708ull, payload);
  ASSERT_GE(wire.size(), 3u);
  EXPECT_EQ(wire.front(), 0);
  EXPECT_EQ(wire.back(), 0);
  // No zero inside: that is what makes 0x00 a delimiter.
  for (std::size_t i = 1; i + 1 < wire.size(); ++i) EXPECT_NE(wire[i], 0) << i;
  std::vector<std::uint8_t> inner(wire.begin() + 1, wire.end() - 1);
  const long n = CobsDecodeInPlace(inner.data(), inner.size());
  ASSERT_EQ(n, static_cast<long>(kHeaderBytes + payload.size() + kCrcBytes));
  // Header bytes as the docs' table lays them out.
  const std::vector<std::uint8_t> header = {1, 0x82, 0x34, 0x12, 5, 0, 0, 0,
                                            8, 7,    6,    5,    4, 3, 2, 1};
  EXPECT_THAT(std::vector<std::uint8_t>(inner.begin(), inner.begin() + 16),
              ElementsAreArray(header));
  EXPECT_THAT(std::vector<std::uint8_t>(inner.begin() + 16, inner.begin() + 21),
              ElementsAreArray(payload));
  EXPECT_EQ(GetU32(inner.data() + 21), Crc32(inner.data(), 21));
}

TEST(MessageWriterTest, ALengthMismatchSendsABadCrc) {
  VectorSink sink;
  MessageWriter writer(sink);
  writer.Begin(MessageType::kFrame, 1, 10, 0);
  const std::uint8_t three[3] = {1, 2, 3};
  writer.Put(three, 3);
  EXPECT_FALSE(writer.End());
  std::vector<std::uint8_t> buffer(256);
  MessageParser parser(buffer.data(), buffer.size());
  EXPECT_TRUE(ParseAll(sink.bytes, &parser).empty());
  EXPECT_EQ(parser.counters().crc, 1u);
}

TEST(MessageParserTest, RoundTripsEveryHeaderFieldAndLongPayloads) {
  std::vector<std::uint8_t> buffer(MessageParser::EncodedCapacity(kMaxPayloadBytes));
  MessageParser parser(buffer.data(), buffer.size());
  for (std::size_t length :
       {std::size_t{0}, std::size_t{1}, std::size_t{253}, std::size_t{254}, std::size_t{255},
        std::size_t{508}, std::size_t{4096 + 16}, std::size_t{kMaxPayloadBytes}}) {
    const auto payload = RandomBytes(length, length + 7);
    const auto wire = Encode(MessageType::kFrame, static_cast<std::uint16_t>(length),
                             0xFEDCBA9876543210ull - length, payload);
    const auto got = ParseAll(wire, &parser);
    ASSERT_EQ(got.size(), 1u) << length;
    EXPECT_EQ(got[0].header.version, kProtocolVersion);
    EXPECT_EQ(got[0].header.type, MessageType::kFrame);
    EXPECT_EQ(got[0].header.sequence, static_cast<std::uint16_t>(length));
    EXPECT_EQ(got[0].header.payload_length, length);
    EXPECT_EQ(got[0].header.timestamp_us, 0xFEDCBA9876543210ull - length);
    EXPECT_EQ(got[0].payload, payload) << length;
    // Worst-case COBS overhead: one code byte per 254, plus two delimiters and a final code.
    const std::size_t raw = kHeaderBytes + length + kCrcBytes;
    EXPECT_LE(wire.size(), raw + raw / 254 + 3);
  }
  EXPECT_EQ(parser.counters().errors, 0u);
}

TEST(PayloadTest, IdentifySetModeAndFrameInfoRoundTrip) {
  IdentifyPayload id;
  id.firmware_major = 1;
  id.firmware_minor = 2;
  id.firmware_patch = 3;
  id.chip_status = 2;
  id.probe_sum_abs_change_codes = 0xBEEF;
  id.array_rows = 128;
  id.array_cols = 256;
  std::strcpy(id.board, "nucleo-f446re");
  std::uint8_t bytes[IdentifyPayload::kBytes];
  EncodeIdentify(id, bytes);
  IdentifyPayload back;
  ASSERT_TRUE(DecodeIdentify(bytes, sizeof bytes, &back));
  EXPECT_EQ(back.firmware_major, 1);
  EXPECT_EQ(back.firmware_minor, 2);
  EXPECT_EQ(back.firmware_patch, 3);
  EXPECT_EQ(back.chip_status, 2);
  EXPECT_EQ(back.probe_sum_abs_change_codes, 0xBEEF);
  EXPECT_EQ(back.array_rows, 128);
  EXPECT_EQ(back.array_cols, 256);
  EXPECT_STREQ(back.board, "nucleo-f446re");
  EXPECT_FALSE(DecodeIdentify(bytes, sizeof bytes - 1, &back));

  SetModePayload mode;
  mode.bin_rows = 4;
  mode.bin_cols = 8;
  mode.first_row = 32;
  mode.first_col = 96;
  mode.rows = 64;
  mode.cols = 128;
  mode.bias_count = 2;
  mode.bias_address[0] = 0x01;
  mode.bias_value[0] = 40;
  mode.bias_address[1] = 0x19;
  mode.bias_value[1] = 60;
  std::uint8_t mode_bytes[64];
  const std::size_t n = EncodeSetMode(mode, mode_bytes);
  EXPECT_EQ(n, SetModePayload::kFixedBytes + 4);
  SetModePayload mode_back;
  ASSERT_TRUE(DecodeSetMode(mode_bytes, n, &mode_back));
  EXPECT_EQ(mode_back.bin_rows, 4);
  EXPECT_EQ(mode_back.bin_cols, 8);
  EXPECT_EQ(mode_back.first_row, 32);
  EXPECT_EQ(mode_back.first_col, 96);
  EXPECT_EQ(mode_back.rows, 64);
  EXPECT_EQ(mode_back.cols, 128);
  EXPECT_EQ(mode_back.bias_count, 2);
  EXPECT_EQ(mode_back.bias_address[1], 0x19);
  EXPECT_EQ(mode_back.bias_value[1], 60);
  EXPECT_FALSE(DecodeSetMode(mode_bytes, n - 1, &mode_back));

  FrameInfo info;
  info.rows = 16;
  info.cols = 8;
  info.bin_rows = 8;
  info.bin_cols = 2;
  info.request_sequence = 77;
  info.frame_index = 123456;
  info.readout_us = 999;
  std::vector<std::uint8_t> frame(FrameInfo::kBytes + 16 * 8);
  EncodeFrameInfo(info, frame.data());
  FrameInfo info_back;
  ASSERT_TRUE(DecodeFrameInfo(frame.data(), frame.size(), &info_back));
  EXPECT_EQ(info_back.rows, 16);
  EXPECT_EQ(info_back.cols, 8);
  EXPECT_EQ(info_back.bin_rows, 8);
  EXPECT_EQ(info_back.bin_cols, 2);
  EXPECT_EQ(info_back.request_sequence, 77);
  EXPECT_EQ(info_back.frame_index, 123456u);
  EXPECT_EQ(info_back.readout_us, 999u);
  EXPECT_FALSE(DecodeFrameInfo(frame.data(), frame.size() - 1, &info_back));
}

// The status payload's byte layout, written out by hand: little-endian words
// at 0, 4, ... 32, the clock source and flags at 36 and 37.
TEST(PayloadTest, StatusHasItsDocumentedLayoutAndRefusesOtherSizesAndSources) {
  StatusPayload st;
  st.serial_overruns = 0x01020304;
  st.adc_timeouts = 9;
  st.messages_rejected = 2;
  st.core_clock_hz = 168'000'000;
  st.clock_source = ClockSource::kExternal;
  st.clock_flags = kClockPllFailed;
  std::uint8_t bytes[StatusPayload::kBytes];
  EncodeStatus(st, bytes);
  EXPECT_EQ(bytes[0], 0x04);
  EXPECT_EQ(bytes[3], 0x01);
  EXPECT_EQ(bytes[4], 0xFF);  // serial_line_errors left unknown
  EXPECT_EQ(bytes[16], 9);    // adc_timeouts
  EXPECT_EQ(bytes[20], 2);    // messages_rejected
  EXPECT_EQ(GetU32(bytes + 32), 168'000'000u);
  EXPECT_EQ(bytes[36], 2);
  EXPECT_EQ(bytes[37], kClockPllFailed);
  StatusPayload back;
  ASSERT_TRUE(DecodeStatus(bytes, sizeof bytes, &back));
  EXPECT_EQ(back.serial_overruns, st.serial_overruns);
  EXPECT_EQ(back.serial_line_errors, StatusPayload::kUnknown);
  EXPECT_EQ(back.adc_timeouts, 9u);
  EXPECT_EQ(back.core_clock_hz, 168'000'000u);
  EXPECT_EQ(back.clock_source, ClockSource::kExternal);
  EXPECT_EQ(back.clock_flags, kClockPllFailed);
  EXPECT_FALSE(DecodeStatus(bytes, sizeof bytes - 1, &back));
  bytes[36] = 9;  // no such clock source
  EXPECT_FALSE(DecodeStatus(bytes, sizeof bytes, &back));
  EXPECT_STREQ(ToString(ClockSource::kInternalNoPll), "internal oscillator without PLL");
}

TEST(MessageParserTest, ResynchronisesAfterGarbageAndTruncation) {
  std::vector<std::uint8_t> buffer(MessageParser::EncodedCapacity(1024));
  MessageParser parser(buffer.data(), buffer.size());
  const auto good = Encode(MessageType::kIdentify, 9, 42, RandomBytes(100, 3));
  // Every truncation of a message, followed by garbage, then a whole message.
  std::size_t delivered = 0;
  for (std::size_t cut = 1; cut + 1 < good.size(); ++cut) {
    std::vector<std::uint8_t> stream(good.begin(), good.begin() + cut);
    const auto garbage = RandomBytes(cut % 17, cut);
    stream.insert(stream.end(), garbage.begin(), garbage.end());
    stream.insert(stream.end(), good.begin(), good.end());
    const auto got = ParseAll(stream, &parser);
    ASSERT_EQ(got.size(), 1u) << "cut at " << cut;
    EXPECT_EQ(got[0].header.sequence, 9);
    delivered += got.size();
  }
  EXPECT_EQ(parser.counters().messages, delivered);
  EXPECT_GT(parser.counters().errors, 0u);
}

TEST(MessageParserTest, OverflowDropsToTheNextDelimiter) {
  std::vector<std::uint8_t> buffer(64);
  MessageParser parser(buffer.data(), buffer.size());
  auto stream = Encode(MessageType::kFrame, 1, 0, RandomBytes(200, 1));  // too long for 64
  const auto small = Encode(MessageType::kAck, 2, 0, {0x05, 0x00});
  stream.insert(stream.end(), small.begin(), small.end());
  const auto got = ParseAll(stream, &parser);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].header.sequence, 2);
  EXPECT_EQ(parser.counters().overflow, 1u);
}

// At exactly its capacity a message still parses; one byte more is an
// overflow, counted, with no byte written past the buffer (the buffer is
// sized exactly, so the sanitizer leg would see a write beyond it).
TEST(MessageParserTest, AMessageOfExactlyTheCapacityParsesAndOneMoreOverflows) {
  const auto stream = Encode(MessageType::kFrame, 9, 0, RandomBytes(300, 4));
  ASSERT_EQ(stream.front(), 0);
  ASSERT_EQ(stream.back(), 0);
  const std::size_t encoded = stream.size() - 2;  // between the delimiters
  {
    std::vector<std::uint8_t> buffer(encoded);
    MessageParser parser(buffer.data(), buffer.size());
    const auto got = ParseAll(stream, &parser);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].header.sequence, 9);
    EXPECT_EQ(got[0].payload, RandomBytes(300, 4));
    EXPECT_EQ(parser.counters().overflow, 0u);
  }
  {
    std::vector<std::uint8_t> buffer(encoded - 1);
    MessageParser parser(buffer.data(), buffer.size());
    EXPECT_TRUE(ParseAll(stream, &parser).empty());
    EXPECT_EQ(parser.counters().overflow, 1u);
    EXPECT_EQ(parser.last_error_bytes(), encoded - 1);
  }
}

TEST(MessageParserTest, RejectsAnotherVersionAndALyingLength) {
  std::vector<std::uint8_t> buffer(256);
  MessageParser parser(buffer.data(), buffer.size());
  // Build valid-CRC messages by hand with a wrong version, then a wrong length field.
  auto raw_message = [](std::uint8_t version, std::uint32_t length_field) {
    std::vector<std::uint8_t> raw(kHeaderBytes + 3);
    raw[0] = version;
    raw[1] = static_cast<std::uint8_t>(MessageType::kAck);
    PutU32(raw.data() + 4, length_field);
    raw[16] = 1;
    raw[17] = 2;
    raw[18] = 3;
    std::uint8_t crc[4];
    PutU32(crc, Crc32(raw.data(), raw.size()));
    raw.insert(raw.end(), crc, crc + 4);
    // COBS by the reference rule, for an independent encoding.
    std::vector<std::uint8_t> out = {0};
    std::size_t code_at = out.size();
    out.push_back(0);
    std::uint8_t code = 1;
    for (std::uint8_t b : raw) {
      if (b == 0) {
        out[code_at] = code;
        code_at = out.size();
        out.push_back(0);
        code = 1;
      } else {
        out.push_back(b);
        ++code;
      }
    }
    out[code_at] = code;
    out.push_back(0);
    return out;
  };
  EXPECT_TRUE(ParseAll(raw_message(2, 3), &parser).empty());
  EXPECT_EQ(parser.last_error(), ParseError::kVersion);
  EXPECT_TRUE(ParseAll(raw_message(1, 4), &parser).empty());
  EXPECT_EQ(parser.last_error(), ParseError::kLength);
  EXPECT_EQ(ParseAll(raw_message(1, 3), &parser).size(), 1u);  // the encoding itself is right
}

TEST(MessageParserTest, RandomAndMutatedStreamsNeverCrashOrDeliverCorruptedMessages) {
  // Byte-stream fuzz: random bytes, and valid messages with random mutations.
  std::vector<std::uint8_t> buffer(MessageParser::EncodedCapacity(512));
  MessageParser parser(buffer.data(), buffer.size());
  const auto noise = RandomBytes(1 << 20, 11);
  EXPECT_TRUE(ParseAll(noise, &parser).empty());

  std::mt19937_64 random(5);
  std::size_t intact = 0;
  std::vector<std::uint8_t> stream;
  std::vector<std::vector<std::uint8_t>> sent;
  for (int i = 0; i < 3000; ++i) {
    auto payload = RandomBytes(random() % 400, i);
    auto wire = Encode(MessageType::kFrame, static_cast<std::uint16_t>(i), i, payload);
    if (random() % 3 == 0) {
      const std::size_t at = 1 + random() % (wire.size() - 2);
      wire[at] = static_cast<std::uint8_t>(wire[at] ^ (1u + random() % 255));
    } else {
      ++intact;
    }
    sent.push_back(payload);
    stream.insert(stream.end(), wire.begin(), wire.end());
  }
  const auto got = ParseAll(stream, &parser);
  EXPECT_EQ(got.size(), intact);
  for (const Parsed& p : got) EXPECT_EQ(p.payload, sent[p.header.sequence]);
}

}  // namespace
}  // namespace beeloop::firmware
