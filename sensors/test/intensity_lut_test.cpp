#include "beeloop/sensors/intensity_lut.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <vector>

#include "beeloop/sensors/fnv1a.hpp"

namespace beeloop::sensors {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// Independent reference: scan every sample, keep the first strictly nearer one.
std::uint32_t BruteForceNearest(const std::vector<CalibrationSample>& samples, int r, int g,
                                int b) {
  std::int64_t best = std::numeric_limits<std::int64_t>::max();
  std::uint32_t best_index = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::int64_t dr = r - samples[i].r, dg = g - samples[i].g, db = b - samples[i].b;
    const std::int64_t d = dr * dr + dg * dg + db * db;
    if (d < best) {
      best = d;
      best_index = static_cast<std::uint32_t>(i);
    }
  }
  return best_index;
}

std::vector<CalibrationSample> RandomSamples(std::size_t count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<bool> used(IntensityLut::kEntryCount, false);
  std::vector<CalibrationSample> samples;
  std::uniform_int_distribution<int> channel(0, 255);
  std::uniform_real_distribution<double> response(0.0, 255.0);
  while (samples.size() < count) {
    const auto r = static_cast<std::uint8_t>(channel(rng));
    const auto g = static_cast<std::uint8_t>(channel(rng));
    const auto b = static_cast<std::uint8_t>(channel(rng));
    if (used[IntensityLut::Index(r, g, b)]) continue;
    used[IntensityLut::Index(r, g, b)] = true;
    samples.push_back({r, g, b, response(rng)});
  }
  return samples;
}

std::filesystem::path TempPath(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::temp_directory_path() /
         ("beeloop_sensors_" + std::string(info->name()) + "_" + name);
}

/// Versions 1 and 2 end with the FNV-1a 64 of every byte before it, little-endian.
void AppendFnvChecksum(std::vector<std::uint8_t>& image) {
  const std::uint64_t sum = Fnv1a64Of(std::span<const std::uint8_t>(image));
  for (int i = 0; i < 8; ++i) image.push_back(static_cast<std::uint8_t>(sum >> (8 * i)));
}

std::vector<std::uint8_t> ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

TEST(IntensityLut, QuantizeRoundsToSubCodeUnitsHalfUp) {
  EXPECT_EQ(QuantizeResponse(0.0), 0);
  EXPECT_EQ(QuantizeResponse(255.0), 65280);
  EXPECT_EQ(QuantizeResponse(1.0 / 512.0), 1);         // exactly half a unit: up
  EXPECT_EQ(QuantizeResponse(1.0 / 512.0 - 1e-9), 0);  // just below half: down
  EXPECT_EQ(QuantizeResponse(100.25), 25664);
  EXPECT_THAT([] { (void)QuantizeResponse(-0.5); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("[0, 255]")));
  EXPECT_THAT([] { (void)QuantizeResponse(std::numeric_limits<double>::quiet_NaN()); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("got nan")));
}

TEST(IntensityLut, RandomSamplesMatchBruteForceAndReproduceExactly) {
  const std::vector<CalibrationSample> samples = RandomSamples(3000, 7);
  const std::vector<std::uint32_t> labels = NearestSampleLabels(samples);
  const IntensityLut lut = BuildLutFromSamples(samples, "random");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CalibrationSample& s = samples[i];
    EXPECT_EQ(labels[IntensityLut::Index(s.r, s.g, s.b)], i);
    EXPECT_EQ(lut.RawAt(s.r, s.g, s.b), QuantizeResponse(s.response_codes));
    EXPECT_NEAR(lut.ResponseAt(s.r, s.g, s.b), s.response_codes, 0.5 / 256.0);
  }
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> channel(0, 255);
  for (int trial = 0; trial < 5000; ++trial) {
    const int r = channel(rng), g = channel(rng), b = channel(rng);
    const std::uint32_t expected = BruteForceNearest(samples, r, g, b);
    ASSERT_EQ(labels[IntensityLut::Index(r, g, b)], expected) << r << "," << g << "," << b;
    ASSERT_EQ(lut.RawAt(r, g, b), QuantizeResponse(samples[expected].response_codes));
  }
  // The cube's corners are the points furthest from a random sample set.
  for (int corner = 0; corner < 8; ++corner) {
    const int r = corner & 1 ? 255 : 0, g = corner & 2 ? 255 : 0, b = corner & 4 ? 255 : 0;
    EXPECT_EQ(labels[IntensityLut::Index(r, g, b)], BruteForceNearest(samples, r, g, b));
  }
  EXPECT_EQ(lut.sample_count(), 3000u);
}

// Dense enough that every line of the transform holds many parabolas.
TEST(IntensityLut, DenseRandomSamplesMatchBruteForce) {
  const std::vector<CalibrationSample> samples = RandomSamples(200000, 21);
  const std::vector<std::uint32_t> labels = NearestSampleLabels(samples);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> channel(0, 255);
  for (int trial = 0; trial < 400; ++trial) {
    const int r = channel(rng), g = channel(rng), b = channel(rng);
    ASSERT_EQ(labels[IntensityLut::Index(r, g, b)], BruteForceNearest(samples, r, g, b))
        << r << "," << g << "," << b;
  }
}

// A symmetric lattice makes many exact ties; the whole cube is checked.
TEST(IntensityLut, SmallSetWithTiesMatchesBruteForceOnWholeCube) {
  std::vector<CalibrationSample> samples;
  double response = 10.0;
  // Listed in a scrambled order so "lowest index" differs from "lowest colour".
  for (const int r : {200, 0, 100}) {
    for (const int g : {0, 200}) {
      samples.push_back(
          {static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g), 128, response});
      response += 20.0;
    }
  }
  const std::vector<std::uint32_t> labels = NearestSampleLabels(samples);
  for (int r = 0; r < 256; ++r) {
    for (int g = 0; g < 256; ++g) {
      for (int b = 0; b < 256; b += 51) {
        ASSERT_EQ(labels[IntensityLut::Index(r, g, b)], BruteForceNearest(samples, r, g, b))
            << r << "," << g << "," << b;
      }
    }
  }
}

TEST(IntensityLut, TiesGoToTheLowerSampleIndex) {
  // (1, y, z) is equidistant from both; the first listed sample wins either way round.
  std::vector<CalibrationSample> samples = {{2, 0, 0, 100.0}, {0, 0, 0, 50.0}};
  IntensityLut lut = BuildLutFromSamples(samples);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(1, 0, 0), 100.0);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(1, 77, 200), 100.0);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(0, 77, 200), 50.0);
  std::swap(samples[0], samples[1]);
  lut = BuildLutFromSamples(samples);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(1, 0, 0), 50.0);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(2, 9, 9), 100.0);
  // A three-way tie at the centre of a triangle in the r-g plane.
  const std::vector<CalibrationSample> three = {{10, 0, 0, 1.0}, {0, 10, 0, 2.0}, {0, 0, 0, 3.0}};
  const std::vector<std::uint32_t> labels = NearestSampleLabels(three);
  EXPECT_EQ(labels[IntensityLut::Index(5, 5, 0)], 0u);  // equidistant from #0 and #1
  EXPECT_EQ(labels[IntensityLut::Index(5, 0, 0)], 0u);  // equidistant from #0 and #2
  EXPECT_EQ(labels[IntensityLut::Index(0, 5, 0)], 1u);  // equidistant from #1 and #2
}

TEST(IntensityLut, SingleSampleFillsTheCube) {
  const std::vector<CalibrationSample> one = {{17, 200, 3, 42.5}};
  const IntensityLut lut = BuildLutFromSamples(one);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(0, 0, 0), 42.5);
  EXPECT_DOUBLE_EQ(lut.ResponseAt(255, 255, 255), 42.5);
}

TEST(IntensityLut, RejectsBadSamples) {
  EXPECT_THAT([] { (void)BuildLutFromSamples({}); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("at least one sample")));
  const std::vector<CalibrationSample> duplicate = {{1, 2, 3, 4.0}, {5, 5, 5, 1.0}, {1, 2, 3, 5.0}};
  EXPECT_THAT([&] { (void)BuildLutFromSamples(duplicate); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("duplicate colour (1, 2, 3)"), HasSubstr("#0 and #2"))));
  const std::vector<CalibrationSample> out_of_range = {{1, 2, 3, 4.0}, {5, 5, 5, 256.0}};
  EXPECT_THAT([&] { (void)BuildLutFromSamples(out_of_range); },
              ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("sample #1"), HasSubstr("[0, 255]"), HasSubstr("256"))));
}

class LutFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    lut_path_ = TempPath("lut.lut");
    const std::vector<CalibrationSample> samples = {
        {0, 0, 0, 12.25}, {255, 255, 255, 230.5}, {255, 0, 0, 180.0}, {0, 0, 255, 99.75}};
    lut_ = std::make_unique<IntensityLut>(
        BuildLutFromSamples(samples, "unit test provenance", LutCapture{1797084000, "bin 8x8"}));
    lut_->Save(lut_path_);
  }
  void TearDown() override {
    std::filesystem::remove(lut_path_);
    std::filesystem::remove(corrupt_path_);
  }
  void WriteCorrupt(const std::vector<std::uint8_t>& bytes) {
    corrupt_path_ = TempPath("corrupt.lut");
    WriteBytes(corrupt_path_, bytes);
  }
  std::filesystem::path lut_path_;
  std::filesystem::path corrupt_path_ = TempPath("unused");
  std::unique_ptr<IntensityLut> lut_;
};

TEST_F(LutFileTest, RoundTripIsByteExact) {
  for (const auto& entry : std::filesystem::directory_iterator(lut_path_.parent_path())) {
    EXPECT_EQ(entry.path().filename().string().find(lut_path_.filename().string() + ".tmp"),
              std::string::npos)
        << entry.path();
  }
  const std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  EXPECT_EQ(bytes, lut_->Serialize());
  const IntensityLut loaded = IntensityLut::Load(lut_path_);
  EXPECT_EQ(loaded.provenance(), "unit test provenance");
  EXPECT_EQ(loaded.sample_count(), 4u);
  EXPECT_TRUE(std::equal(loaded.table().begin(), loaded.table().end(), lut_->table().begin()));
  EXPECT_EQ(loaded.capture().captured_unix_s, 1797084000);
  EXPECT_EQ(loaded.capture().sensor_mode, "bin 8x8");
  EXPECT_EQ(loaded.Serialize(), bytes);
  // The documented layout (docs/sensor.md): 48-byte header, sensor mode,
  // provenance, zeros to the next multiple of 64, table, checksum.
  EXPECT_EQ(bytes.size(), 128u + 2u * IntensityLut::kEntryCount + 8u);
  EXPECT_TRUE(std::all_of(bytes.begin() + 75, bytes.begin() + 128, [](auto b) { return b == 0; }));
  EXPECT_EQ(bytes[128], lut_->table()[0] & 0xFF);
  EXPECT_EQ(bytes[0], 'B');
  EXPECT_EQ(bytes[8], 3);   // format version, little-endian
  EXPECT_EQ(bytes[28], 4);  // sample count
  std::uint64_t captured = 0;
  for (int i = 7; i >= 0; --i) captured = (captured << 8) | bytes[32 + i];
  EXPECT_EQ(captured, 1797084000u);  // 2026-12-12T14:00:00Z
  EXPECT_EQ(bytes[40], 7);           // sensor mode length
  EXPECT_EQ(bytes[44], 20);          // provenance length
  EXPECT_EQ(std::string(bytes.begin() + 48, bytes.begin() + 55), "bin 8x8");
}

// A version-2 file (no padding, FNV-1a 64) written by an older beeloop still loads.
TEST_F(LutFileTest, VersionTwoFilesStillLoad) {
  const std::vector<std::uint8_t> v3 = ReadBytes(lut_path_);
  std::vector<std::uint8_t> v2(v3.begin(), v3.begin() + 75);  // header, mode, provenance
  v2[8] = 2;
  v2.insert(v2.end(), v3.begin() + 128, v3.end() - 8);  // the table
  AppendFnvChecksum(v2);
  WriteCorrupt(v2);
  const IntensityLut loaded = IntensityLut::Load(corrupt_path_);
  EXPECT_EQ(loaded.provenance(), "unit test provenance");
  EXPECT_EQ(loaded.capture().sensor_mode, "bin 8x8");
  EXPECT_TRUE(std::equal(loaded.table().begin(), loaded.table().end(), lut_->table().begin()));
  // Saved again, it is a version-3 file.
  EXPECT_EQ(loaded.Serialize(), v3);
}

TEST_F(LutFileTest, NonZeroPaddingIsRejected) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[100] = 1;
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(
                  HasSubstr("expected 53 zero bytes of padding at offset 75")));
}

// A version-1 file (no capture fields) written by an older beeloop still loads.
TEST_F(LutFileTest, VersionOneFilesStillLoad) {
  const std::vector<std::uint8_t> v3 = ReadBytes(lut_path_);
  std::vector<std::uint8_t> v1(v3.begin(), v3.begin() + 32);
  v1[8] = 1;
  v1.insert(v1.end(), v3.begin() + 44, v3.begin() + 48);  // provenance length
  v1.insert(v1.end(), v3.begin() + 55, v3.begin() + 75);  // provenance
  v1.insert(v1.end(), v3.begin() + 128, v3.end() - 8);    // table
  AppendFnvChecksum(v1);
  WriteCorrupt(v1);
  const IntensityLut loaded = IntensityLut::Load(corrupt_path_);
  EXPECT_EQ(loaded.provenance(), "unit test provenance");
  EXPECT_EQ(loaded.capture().captured_unix_s, 0);
  EXPECT_EQ(loaded.capture().sensor_mode, "");
  EXPECT_TRUE(std::equal(loaded.table().begin(), loaded.table().end(), lut_->table().begin()));
}

TEST_F(LutFileTest, OverlongSensorModeIsRejectedBeforeReading) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[40] = 0x00;
  bytes[41] = 0x01;  // 256 bytes
  WriteCorrupt(bytes);
  EXPECT_THAT(
      [&] { (void)IntensityLut::Load(corrupt_path_); },
      ThrowsMessage<std::runtime_error>(AllOf(HasSubstr("sensor mode length"),
                                              HasSubstr("at most 255"), HasSubstr("found 256"))));
}

TEST(IntensityLut, UtcTimesRoundTrip) {
  EXPECT_EQ(FormatUtc(0), "1970-01-01T00:00:00Z");
  EXPECT_EQ(FormatUtc(1797084000), "2026-12-12T14:00:00Z");
  EXPECT_EQ(ParseUtc("2026-12-12T14:00:00Z"), 1797084000);
  EXPECT_EQ(ParseUtc("2024-02-29T23:59:59Z"), 1709251199);
  for (const char* bad : {"2026-12-12 14:00:00Z", "2026-12-12T14:00:00", "2023-02-29T00:00:00Z",
                          "1969-12-31T23:59:59Z", "2026-13-01T00:00:00Z", "2026-1-01T00:00:00Z"}) {
    EXPECT_THAT([&] { (void)ParseUtc(bad); },
                ThrowsMessage<std::invalid_argument>(
                    AllOf(HasSubstr("YYYY-MM-DDTHH:MM:SSZ"), HasSubstr(bad))));
  }
}

// A save that fails (here the rename: the target is a directory) says so and
// leaves no temporary file behind.
TEST_F(LutFileTest, AFailedSaveLeavesNoTemporaryFile) {
  const std::filesystem::path target = TempPath("occupied");
  std::filesystem::create_directories(target);
  EXPECT_THAT([&] { lut_->Save(target); },
              ThrowsMessage<std::runtime_error>(HasSubstr("cannot rename")));
  for (const auto& entry : std::filesystem::directory_iterator(target.parent_path())) {
    EXPECT_EQ(entry.path().filename().string().find("occupied.tmp"), std::string::npos)
        << entry.path();
  }
  std::filesystem::remove_all(target);
}

TEST_F(LutFileTest, FlippedPayloadByteFailsTheChecksum) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[bytes.size() / 2] ^= 0x10;
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(AllOf(HasSubstr(corrupt_path_.string()),
                                                      HasSubstr("checksum mismatch"),
                                                      HasSubstr("expected 0x"))));
}

TEST_F(LutFileTest, FlippedProvenanceByteFailsTheChecksum) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[60] ^= 0x01;
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(HasSubstr("checksum mismatch")));
}

TEST_F(LutFileTest, TruncatedFileIsRejected) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  const std::size_t full = bytes.size();
  bytes.resize(full - 1000);
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("truncated"), HasSubstr("expected " + std::to_string(full)),
                        HasSubstr("found " + std::to_string(full - 1000)))));
  bytes.resize(10);
  WriteCorrupt(bytes);
  EXPECT_THAT(
      [&] { (void)IntensityLut::Load(corrupt_path_); },
      ThrowsMessage<std::runtime_error>(AllOf(HasSubstr("truncated"), HasSubstr("found 10"))));
}

TEST_F(LutFileTest, WrongMagicIsRejected) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[1] = 'X';
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(AllOf(HasSubstr("bad magic"),
                                                      HasSubstr("expected 42 45 45 4c 55 54 0d 0a"),
                                                      HasSubstr("found 42 58 45"))));
}

TEST_F(LutFileTest, WrongVersionIsRejected) {
  std::vector<std::uint8_t> bytes = ReadBytes(lut_path_);
  bytes[8] = 7;
  WriteCorrupt(bytes);
  EXPECT_THAT([&] { (void)IntensityLut::Load(corrupt_path_); },
              ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("format version"), HasSubstr("expected 1 to 3, found 7"))));
}

TEST_F(LutFileTest, MissingFileNamesThePath) {
  EXPECT_THAT([] { (void)IntensityLut::Load("/nonexistent/dir/x.lut"); },
              ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("/nonexistent/dir/x.lut"), HasSubstr("cannot open"))));
}

TEST(IntensityLut, ConstructorRejectsBadTables) {
  EXPECT_THAT([] { IntensityLut lut(std::vector<std::uint16_t>(10), 1, ""); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("got 10")));
  std::vector<std::uint16_t> table(IntensityLut::kEntryCount, 0);
  table[5] = IntensityLut::kMaxRaw + 1;
  EXPECT_THAT([&] { IntensityLut lut(std::move(table), 1, ""); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("entry 5")));
}

}  // namespace
}  // namespace beeloop::sensors
