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
  r.attitude = {0.001 * i, -0.5 * i};
  r.frame.focal_x_px = 31.5;  // a 2 x 4 binning's shape
  r.frame.focal_y_px = 63.0;
  r.flow = FlowEstimate{r.frame.time_s, 1.5 * i, -2.25 * i, 0.5, 100 + i};
  if (r.phase == FramePhase::kLoop) r.command = {1e-3 * i, -1e-7 * i};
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
  EXPECT_EQ(a.attitude.psi_rad, b.attitude.psi_rad);
  // What the flow plugin was handed: the frame's attitude and optics.
  EXPECT_EQ(b.frame.psi_rad, a.attitude.psi_rad);
  EXPECT_EQ(b.frame.focal_x_px, a.frame.focal_x_px);
  EXPECT_EQ(b.frame.focal_y_px, a.frame.focal_y_px);
  EXPECT_EQ(a.attitude.psidot_radps, b.attitude.psidot_radps);
  EXPECT_EQ(a.flow.flow_x_px_per_s, b.flow.flow_x_px_per_s);
  EXPECT_EQ(a.flow.flow_y_px_per_s, b.flow.flow_y_px_per_s);
  EXPECT_EQ(a.flow.confidence, b.flow.confidence);
  EXPECT_EQ(a.flow.valid_pixels, b.flow.valid_pixels);
  if (std::isnan(a.command.thrust_N)) {
    EXPECT_TRUE(std::isnan(b.command.thrust_N));
  } else {
    EXPECT_EQ(a.command.thrust_N, b.command.thrust_N);
    EXPECT_EQ(a.command.torque_Nm, b.command.torque_Nm);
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
  EXPECT_THAT(damaged([&] { Poke(copy, 8, std::string("\x07\0\0\0", 4)); }),
              AllOf(HasSubstr("byte 8"), HasSubstr("expected version 1, found 7")));
  EXPECT_THAT(damaged([&] { Poke(copy, 16, std::string("\xff\xff\0\0", 4)); }),
              HasSubstr("expected an image of at most 4096x4096"));
  // A record's pixel count that disagrees with the header.
  EXPECT_THAT(damaged([&] { Poke(copy, 64 + 76, std::string("\x05\0\0\0", 4)); }),
              AllOf(HasSubstr("byte 64"), HasSubstr("64 pixel bytes")));
  // Cut short: the index no longer ends the file where the header says.
  EXPECT_THAT(damaged([&] { Truncate(copy, fs::file_size(copy) - 3); }),
              HasSubstr("expected an index of 6 records"));
  EXPECT_THAT(damaged([&] { Truncate(copy, 10); }), HasSubstr("a shorter file"));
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
