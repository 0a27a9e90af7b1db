// beeloop_fuzz_seeds OUT_DIR: writes seed inputs made by the project's own
// writers into OUT_DIR/<target>/ (run_fuzzers.sh calls it before fuzzing), so
// that the seeds follow the formats as they change: LUT headers from
// IntensityLut::Serialize, CSVs from WriteCalibrationCsv, wire messages from
// MessageWriter. Hand-made seeds live in tests/fuzz/corpus/<target>/.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/firmware/protocol.hpp"
#include "beeloop/sensors/calibration_csv.hpp"
#include "beeloop/sensors/intensity_lut.hpp"

namespace fs = std::filesystem;
namespace fw = beeloop::firmware;
namespace sensors = beeloop::sensors;

namespace {

using Bytes = std::vector<std::uint8_t>;

void WriteSeed(const fs::path& dir, const std::string& name, const Bytes& bytes) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + (dir / name).string());
}

Bytes Cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

class VectorSink final : public fw::ByteSink {
 public:
  void Write(const std::uint8_t* data, std::size_t n) override {
    bytes.insert(bytes.end(), data, data + n);
  }
  Bytes bytes;
};

Bytes Message(fw::MessageType type, std::uint16_t sequence, const Bytes& payload) {
  VectorSink sink;
  fw::MessageWriter writer(sink);
  writer.Begin(type, sequence, static_cast<std::uint32_t>(payload.size()), 1'000'000);
  writer.Put(payload.data(), payload.size());
  (void)writer.End();
  return sink.bytes;
}

Bytes Identify() {
  fw::IdentifyPayload id;
  id.firmware_minor = 1;
  id.array_rows = 128;
  id.array_cols = 256;
  std::snprintf(id.board, sizeof id.board, "emulated-bench");
  Bytes payload(fw::IdentifyPayload::kBytes);
  fw::EncodeIdentify(id, payload.data());
  return payload;
}

Bytes SetMode() {
  fw::SetModePayload mode;
  mode.bin_rows = mode.bin_cols = 2;
  mode.rows = 64;
  mode.cols = 128;
  mode.bias_count = 2;
  mode.bias_address[0] = 0x10;
  mode.bias_value[0] = 0x20;
  mode.bias_address[1] = 0x11;
  mode.bias_value[1] = 0x21;
  Bytes payload(fw::SetModePayload::kFixedBytes + 2 * fw::SetModePayload::kMaxBiases);
  payload.resize(fw::EncodeSetMode(mode, payload.data()));
  return payload;
}

Bytes Frame(std::uint16_t rows, std::uint16_t cols, std::uint16_t request_sequence) {
  fw::FrameInfo info;
  info.rows = rows;
  info.cols = cols;
  info.request_sequence = request_sequence;
  info.frame_index = 7;
  info.readout_us = 2700;
  Bytes payload(fw::FrameInfo::kBytes + std::size_t{rows} * cols);
  fw::EncodeFrameInfo(info, payload.data());
  for (std::size_t i = fw::FrameInfo::kBytes; i < payload.size(); ++i) {
    payload[i] = static_cast<std::uint8_t>(i * 37);  // zeros too: COBS blocks of every length
  }
  return payload;
}

Bytes Ack(fw::MessageType acked, fw::ChipStatus status) {
  return {static_cast<std::uint8_t>(acked), static_cast<std::uint8_t>(status)};
}

Bytes Error(const std::string& text) {
  Bytes payload = {static_cast<std::uint8_t>(fw::ErrorCode::kChip),
                   static_cast<std::uint8_t>(fw::MessageType::kCapture)};
  payload.insert(payload.end(), text.begin(), text.end());
  return payload;
}

void ProtocolSeeds(const fs::path& out) {
  using T = fw::MessageType;
  const fs::path dir = out / "firmware_protocol";
  const Bytes hello = Message(T::kHello, 0, {});
  const Bytes identify = Message(T::kIdentify, 1, Identify());
  const Bytes set_mode = Message(T::kSetMode, 2, SetMode());
  const Bytes ack = Message(T::kAck, 3, Ack(T::kSetMode, fw::ChipStatus::kOk));
  const Bytes frame = Message(T::kFrame, 4, Frame(8, 8, 5));
  const Bytes big_frame = Message(T::kFrame, 5, Frame(32, 32, fw::FrameInfo::kStreamed));
  const Bytes error = Message(T::kError, 6, Error("chip: no chip answering"));
  const Bytes period = {0x10, 0x27, 0, 0};  // 10 ms
  WriteSeed(dir, "hello", hello);
  WriteSeed(dir, "identify", identify);
  WriteSeed(dir, "set_mode", set_mode);
  WriteSeed(dir, "start_stream", Message(T::kStartStream, 7, period));
  WriteSeed(dir, "ack", ack);
  WriteSeed(dir, "frame_8x8", frame);
  WriteSeed(dir, "frame_32x32", big_frame);
  WriteSeed(dir, "error", error);
  // Garbage between messages: the parser resynchronises at each delimiter.
  WriteSeed(dir, "mixed",
            Cat({{0x41, 0x42, 0x43}, hello, {0x07, 0x01}, frame, ack, {0xFF, 0xFE}, error}));

  // The link target: a first byte choosing the call, then what the board sends.
  const fs::path link = out / "firefly_link";
  // The link's first request has sequence 0: the frame answering it says so.
  const Bytes answer = Message(T::kFrame, 10, Frame(8, 8, 0));
  const Bytes streamed = Message(T::kFrame, 9, Frame(4, 4, fw::FrameInfo::kStreamed));
  WriteSeed(link, "frame", Cat({{0}, answer}));
  WriteSeed(link, "stale_then_frame", Cat({{0}, streamed, Message(T::kFrame, 12, Frame(2, 2, 0))}));
  WriteSeed(link, "error_then_frame", Cat({{0}, error, answer}));
  WriteSeed(link, "identify", Cat({{1}, Message(T::kIdentify, 0, Identify())}));
  WriteSeed(link, "identify_after_garbage", Cat({{1}, {0x13, 0x37}, identify}));
  WriteSeed(link, "set_mode_ok", Cat({{2}, ack}));
  WriteSeed(link, "set_mode_refused",
            Cat({{2}, Message(T::kAck, 3, Ack(T::kSetMode, fw::ChipStatus::kBadMode))}));
}

void LutSeeds(const fs::path& out) {
  std::vector<std::uint16_t> table(sensors::IntensityLut::kEntryCount);
  for (std::size_t i = 0; i < table.size(); ++i) {
    table[i] = static_cast<std::uint16_t>(i % (sensors::IntensityLut::kMaxRaw + 1));
  }
  sensors::LutCapture capture;
  capture.captured_unix_s = 1'797'343'200;  // 2026-12-15T14:00:00Z
  capture.sensor_mode = "bin 2x2, rows 0+64, cols 0+128";
  const sensors::IntensityLut lut(std::move(table), 17576, "fuzz seed: synthetic table", capture);
  const Bytes image = lut.Serialize();
  const std::size_t head = image.size() - sensors::IntensityLut::kEntryCount * 2 - 8;
  const Bytes header(image.begin(), image.begin() + static_cast<std::ptrdiff_t>(head));
  const fs::path dir = out / "lut";
  // lut_fuzzer.cpp: an odd first byte and a table entry, then the header (table appended).
  WriteSeed(dir, "complete_v2", Cat({{1, 0x00, 0x20}, header}));
  WriteSeed(dir, "complete_v2_entry_over_range", Cat({{1, 0xFF, 0xFF}, header}));
  // An even first byte: the file image as it is (here cut short, as a copy that failed).
  WriteSeed(dir, "truncated_header", Cat({{0}, Bytes(header.begin(), header.begin() + 40)}));
  WriteSeed(dir, "truncated_table", Cat({{0}, header, Bytes(image.end() - 64, image.end())}));
}

void CsvSeeds(const fs::path& out) {
  const std::vector<sensors::CalibrationSample> samples = {
      {0, 0, 0, 3.25}, {255, 255, 255, 250.0}, {12, 200, 7, 1.0 / 3.0}, {128, 64, 32, 0.0}};
  sensors::CalibrationMetadata metadata;
  metadata.Add("captured_utc", "2026-12-15T14:00:00Z");
  metadata.Add("sensor_mode", "bin 2x2, rows 0+64, cols 0+128");
  metadata.Add("device", "/dev/ttyACM0");
  const auto text = [](const std::vector<sensors::CalibrationSample>& s,
                       const sensors::CalibrationMetadata& m) {
    std::ostringstream csv;
    sensors::WriteCalibrationCsv(csv, s, m);
    const std::string t = csv.str();
    return Bytes(t.begin(), t.end());
  };
  const fs::path dir = out / "calibration_csv";
  // calibration_csv_fuzzer.cpp: an even first byte requires rows, an odd one does not.
  WriteSeed(dir, "with_metadata", Cat({{0}, text(samples, metadata)}));
  WriteSeed(dir, "plain", Cat({{0}, text(samples, {})}));
  WriteSeed(dir, "journal_no_rows", Cat({{1}, text({}, metadata)}));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const fs::path out = argv[1];
  ProtocolSeeds(out);
  LutSeeds(out);
  CsvSeeds(out);
  return 0;
}
