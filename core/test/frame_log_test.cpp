// frames.bfl (core/include/beeloop/core/frame_log.hpp): what the writer puts
// in, the reader gives back; a log the run never finished is still read; a
// damaged one is refused with its byte offset.

#include "beeloop/core/frame_log.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "beeloop/core/errors.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using beeloop::FlowEstimate;
using beeloop::FrameLogReader;
using beeloop::FrameLogWriter;
using beeloop::FramePhase;
using beeloop::FrameRecord;
using ::testing::AllOf;
using ::testing::HasSubstr;

/// Record i of a made-up run: pixels, pose and flow all derived from i.
FrameRecord MakeRecord(int i, int width, int height) {
  FrameRecord r;
  r.phase = i < 3 ? FramePhase::kCalibrationLateral : FramePhase::kLoop;
  r.index = i < 3 ? i : i - 3;
  r.frame.time_s = 0.01 * i;
  r.frame.fresh = i % 5 != 4;  // every fifth frame lost on the link
  r.frame.exposure_time_s = i % 2 ? 0.01 * i - 0.002 : std::nan("");
  r.frame.image = beeloop::Image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x)
      r.frame.image.at(x, y) = static_cast<std::uint8_t>(x * 7 + y * 3 + i);
  }
  r.attitude =
      i % 3 ? beeloop::Attitude{beeloop::Quaternion::FromAxisAngle({0.6, 0.0, 0.8}, 0.001 * i),
                                {0.1 * i, 0.2, -0.5 * i}}
            : beeloop::Attitude::Planar(0.001 * i, -0.5 * i);
  // What the flow was handed: the same turned into a mounted sensor's axes.
  r.frame.attitude = {r.attitude.orientation * beeloop::Quaternion::FromAxisAngle({0, 1, 0}, -1.5),
                      {0.5 * i, 0.1, 0.2 * i},
                      std::nan("")};
  r.frame.focal_x_px = 31.5;  // a 2 x 4 binning's shape
  r.frame.focal_y_px = 63.0;
  r.flow = FlowEstimate{r.frame.time_s, 1.5 * i, -2.25 * i, 0.5, 100 + i};
  if (r.phase == FramePhase::kLoop) r.command = {1e-3 * i, {2e-8 * i, 3e-9, -1e-7 * i}};
  return r;
}

void ExpectSame(const FrameRecord& a, const FrameRecord& b) {
  EXPECT_EQ(a.phase, b.phase);
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.frame.fresh, b.frame.fresh);
  EXPECT_EQ(a.frame.time_s, b.frame.time_s);
  if (std::isnan(a.frame.exposure_time_s)) {
    EXPECT_TRUE(std::isnan(b.frame.exposure_time_s));
  } else {
    EXPECT_EQ(a.frame.exposure_time_s, b.frame.exposure_time_s);
  }
  EXPECT_EQ(a.attitude.orientation, b.attitude.orientation);
  EXPECT_EQ(a.attitude.angular_velocity_radps, b.attitude.angular_velocity_radps);
  EXPECT_EQ(std::isnan(a.attitude.planar_psi_rad), std::isnan(b.attitude.planar_psi_rad));
  if (!std::isnan(a.attitude.planar_psi_rad)) {
    EXPECT_EQ(a.attitude.planar_psi_rad, b.attitude.planar_psi_rad);
  }
  // What the flow plugin was handed: the frame's attitude and optics.
  EXPECT_EQ(b.frame.attitude.orientation, a.frame.attitude.orientation);
  EXPECT_EQ(b.frame.attitude.angular_velocity_radps, a.frame.attitude.angular_velocity_radps);
  EXPECT_TRUE(std::isnan(b.frame.attitude.planar_psi_rad));
  EXPECT_EQ(b.frame.focal_x_px, a.frame.focal_x_px);
  EXPECT_EQ(b.frame.focal_y_px, a.frame.focal_y_px);
  EXPECT_EQ(a.flow.flow_x_px_per_s, b.flow.flow_x_px_per_s);
  EXPECT_EQ(a.flow.flow_y_px_per_s, b.flow.flow_y_px_per_s);
  EXPECT_EQ(a.flow.confidence, b.flow.confidence);
  EXPECT_EQ(a.flow.valid_pixels, b.flow.valid_pixels);
  if (std::isnan(a.command.thrust_N)) {
    EXPECT_TRUE(std::isnan(b.command.thrust_N));
  } else {
    EXPECT_EQ(a.command.thrust_N, b.command.thrust_N);
    EXPECT_EQ(a.command.torque_body_Nm, b.command.torque_body_Nm);
  }
  if (a.frame.fresh) {
    ASSERT_EQ(b.frame.image.width(), a.frame.image.width());
    ASSERT_EQ(b.frame.image.height(), a.frame.image.height());
    EXPECT_EQ(std::memcmp(a.frame.image.data(), b.frame.image.data(), a.frame.image.size_bytes()),
              0);
  } else {
    EXPECT_TRUE(b.frame.image.empty());
  }
}

void Truncate(const fs::path& path, std::uintmax_t size) { fs::resize_file(path, size); }

void Poke(const fs::path& path, std::streamoff offset, const std::string& bytes) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(offset);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

class FrameLogTest : public ::testing::Test {
 protected:
  const beeloop::testing::TempDir dir_{"frame_log"};
  const fs::path path_ = dir_.path() / FrameLogWriter::kFileName;
};

TEST_F(FrameLogTest, WhatIsWrittenIsReadBack) {
  constexpr int kWidth = 13, kHeight = 7, kCount = 23;  // 91 px: records need padding
  {
    FrameLogWriter writer(path_, 0.01);
    for (int i = 0; i < kCount; ++i) writer.Append(MakeRecord(i, kWidth, kHeight));
    writer.Finish();
  }
  const FrameLogReader reader(path_);
  EXPECT_TRUE(reader.complete());
  EXPECT_EQ(reader.width(), kWidth);
  EXPECT_EQ(reader.height(), kHeight);
  EXPECT_EQ(reader.loop_period_s(), 0.01);
  ASSERT_EQ(reader.size(), static_cast<std::size_t>(kCount));
  for (int i = 0; i < kCount; ++i) ExpectSame(MakeRecord(i, kWidth, kHeight), reader.Read(i));
}

TEST_F(FrameLogTest, UnknownOpticsReadBackAsNaN) {
  {
    FrameLogWriter writer(path_, 0.01);
    FrameRecord r = MakeRecord(0, 8, 8);
    r.frame.focal_x_px = std::nan("");
    r.frame.focal_y_px = std::nan("");
    writer.Append(r);
    writer.Finish();
  }
  const FrameLogReader reader(path_);
  EXPECT_TRUE(std::isnan(reader.Read(0).frame.focal_x_px));
  EXPECT_TRUE(std::isnan(reader.Read(0).frame.focal_y_px));
}

TEST_F(FrameLogTest, ALogTheRunNeverFinishedKeepsItsWholeRecords) {
  constexpr int kWidth = 16, kHeight = 8, kCount = 10;
  {
    FrameLogWriter writer(path_, 0.01);
    for (int i = 0; i < kCount; ++i) writer.Append(MakeRecord(i, kWidth, kHeight));
    // No Finish: the destructor flushes, as when an exception ends a run.
  }
  // And the last record is cut in half, as by a kill during a write.
  Truncate(path_, fs::file_size(path_) - 40);
  const FrameLogReader reader(path_);
  EXPECT_FALSE(reader.complete());
  EXPECT_EQ(reader.width(), kWidth);
  ASSERT_EQ(reader.size(), static_cast<std::size_t>(kCount - 1));
  for (int i = 0; i < kCount - 1; ++i) ExpectSame(MakeRecord(i, kWidth, kHeight), reader.Read(i));
}

TEST_F(FrameLogTest, DamageIsBadInputNamingTheByte) {
  {
    FrameLogWriter writer(path_, 0.01);
    for (int i = 0; i < 6; ++i) writer.Append(MakeRecord(i, 8, 8));
    writer.Finish();
  }
  const fs::path copy = dir_.path() / "copy.bfl";
  auto damaged = [&](auto&& damage) {
    fs::copy_file(path_, copy, fs::copy_options::overwrite_existing);
    damage();
    try {
      FrameLogReader reader(copy);
    } catch (const beeloop::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(damaged([&] { Poke(copy, 0, "PNG!"); }),
              AllOf(HasSubstr("copy.bfl: byte 0"), HasSubstr("BLFRAMES")));
  EXPECT_THAT(
      damaged([&] { Poke(copy, 8, std::string("\x07\0\0\0", 4)); }),
      AllOf(HasSubstr("byte 8"), HasSubstr("expected version 3 (or 2"), HasSubstr("found 7")));
  EXPECT_THAT(damaged([&] { Poke(copy, 16, std::string("\xff\xff\0\0", 4)); }),
              HasSubstr("expected an image of at most 4096x4096"));
  // A record's pixel count that disagrees with the header.
  EXPECT_THAT(damaged([&] { Poke(copy, 64 + 124, std::string("\x05\0\0\0", 4)); }),
              AllOf(HasSubstr("byte 64"), HasSubstr("64 pixel bytes")));
  // Cut short: the index no longer ends the file where the header says.
  EXPECT_THAT(damaged([&] { Truncate(copy, fs::file_size(copy) - 3); }),
              HasSubstr("expected an index of 6 records"));
  EXPECT_THAT(damaged([&] { Truncate(copy, 10); }), HasSubstr("a shorter file"));
}

/// Appends `value`'s bytes (little-endian, as the format is).
template <typename T>
void PutBytes(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof value);
}

TEST_F(FrameLogTest, AVersionOneLogOfBeeloop0xIsReadAsPlanar) {
  // Written byte by byte from the 0.x layout (docs/recording.md): a 64-byte header, one loop
  // record with a 96-byte head (psi, psi', one torque) and 2 x 2 pixels padded to 8, the index.
  std::string bytes = "BLFRAMES";
  PutBytes<std::uint32_t>(&bytes, 1);
  PutBytes<std::uint32_t>(&bytes, 64);
  PutBytes<std::uint32_t>(&bytes, 2);  // width
  PutBytes<std::uint32_t>(&bytes, 2);  // height
  PutBytes<double>(&bytes, 0.01);
  PutBytes<std::uint64_t>(&bytes, 1);            // count
  PutBytes<std::uint64_t>(&bytes, 64 + 96 + 8);  // index offset
  PutBytes<double>(&bytes, 0.0);
  PutBytes<double>(&bytes, 0.0);
  bytes += "FREC";
  bytes += std::string("\0\1\0\0", 4);  // phase loop, fresh
  PutBytes<std::int64_t>(&bytes, 7);
  for (double v : {0.07, std::nan(""), 0.25, -1.5, 3.0, -4.0, 0.75}) PutBytes<double>(&bytes, v);
  PutBytes<std::int32_t>(&bytes, 4);
  PutBytes<std::uint32_t>(&bytes, 4);
  PutBytes<double>(&bytes, 1e-3);
  PutBytes<double>(&bytes, -2e-8);
  bytes += std::string("\x0a\x0b\x0c\x0d\0\0\0\0", 8);
  PutBytes<std::uint64_t>(&bytes, 64);
  ASSERT_EQ(bytes.size(), 64U + 96 + 8 + 8);
  {
    std::ofstream out(path_, std::ios::binary);
    out << bytes;
  }
  const FrameLogReader log(path_);
  ASSERT_EQ(log.size(), 1U);
  const FrameRecord r = log.Read(0);
  EXPECT_EQ(r.index, 7);
  EXPECT_EQ(r.attitude.PlanarPsi(), 0.25);
  EXPECT_EQ(r.attitude.orientation, beeloop::PlanarOrientation(0.25));
  EXPECT_EQ(r.attitude.angular_velocity_radps, (beeloop::Vec3{0, 0, -1.5}));
  EXPECT_EQ(r.frame.attitude.orientation, r.attitude.orientation);
  EXPECT_EQ(r.flow.flow_x_px_per_s, 3.0);
  EXPECT_EQ(r.flow.confidence, 0.75);
  EXPECT_EQ(r.command.thrust_N, 1e-3);
  EXPECT_EQ(r.command.torque_body_Nm, (beeloop::Vec3{0, 0, -2e-8}));
  EXPECT_EQ(r.frame.image.at(1, 1), 0x0d);
}

TEST_F(FrameLogTest, AVersionTwoLogGivesTheFlowTheControllersAttitude) {
  // The 1.0 layout before the frame's own attitude: a 160-byte record head.
  std::string bytes = "BLFRAMES";
  PutBytes<std::uint32_t>(&bytes, 2);
  PutBytes<std::uint32_t>(&bytes, 64);
  PutBytes<std::uint32_t>(&bytes, 2);  // width
  PutBytes<std::uint32_t>(&bytes, 2);  // height
  PutBytes<double>(&bytes, 0.01);
  PutBytes<std::uint64_t>(&bytes, 1);             // count
  PutBytes<std::uint64_t>(&bytes, 64 + 160 + 8);  // index offset
  PutBytes<double>(&bytes, 0.0);
  PutBytes<double>(&bytes, 0.0);
  bytes += "FREC";
  bytes += std::string("\0\1\0\0", 4);  // phase loop, fresh
  PutBytes<std::int64_t>(&bytes, 7);
  // time, exposure, quaternion, rates, planar psi, flow u, v, confidence
  for (double v :
       {0.07, std::nan(""), 0.5, 0.5, 0.5, 0.5, 0.1, 0.2, 0.3, std::nan(""), 3.0, -4.0, 0.75}) {
    PutBytes<double>(&bytes, v);
  }
  PutBytes<std::int32_t>(&bytes, 4);
  PutBytes<std::uint32_t>(&bytes, 4);
  for (double v : {1e-3, 1e-8, 2e-8, 3e-8}) PutBytes<double>(&bytes, v);
  bytes += std::string("\x0a\x0b\x0c\x0d\0\0\0\0", 8);
  PutBytes<std::uint64_t>(&bytes, 64);
  ASSERT_EQ(bytes.size(), 64U + 160 + 8 + 8);
  {
    std::ofstream out(path_, std::ios::binary);
    out << bytes;
  }
  const FrameLogReader log(path_);
  ASSERT_EQ(log.size(), 1U);
  const FrameRecord r = log.Read(0);
  EXPECT_EQ(r.attitude.orientation, (beeloop::Quaternion{0.5, 0.5, 0.5, 0.5}));
  EXPECT_EQ(r.frame.attitude.orientation, r.attitude.orientation);
  EXPECT_EQ(r.frame.attitude.angular_velocity_radps, (beeloop::Vec3{0.1, 0.2, 0.3}));
  EXPECT_EQ(r.flow.flow_y_px_per_s, -4.0);
  EXPECT_EQ(r.command.torque_body_Nm, (beeloop::Vec3{1e-8, 2e-8, 3e-8}));
  EXPECT_EQ(r.frame.image.at(1, 1), 0x0d);
}

TEST_F(FrameLogTest, FramesOfAnotherSizeOrColourAreRefused) {
  FrameLogWriter writer(path_, 0.01);
  writer.Append(MakeRecord(0, 8, 8));
  EXPECT_THROW(writer.Append(MakeRecord(1, 8, 9)), beeloop::Error);
  FrameRecord colour = MakeRecord(2, 8, 8);
  colour.frame.image = beeloop::Image(8, 8, 3);
  EXPECT_THROW(writer.Append(colour), beeloop::Error);
}

}  // namespace
