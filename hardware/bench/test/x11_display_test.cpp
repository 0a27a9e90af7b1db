// X11Display and X11ScreenSource against a real X server: each test starts its
// own Xvfb (Debian package xvfb) and stops it afterwards; where Xvfb is not
// installed the tests that need it are skipped with the package to install.
// What is checked is what the chip would see: the frame read back from the
// server's screen, pixel by pixel, against the source image and the
// nearest-neighbour mapping written out here.

#include "beeloop/hardware/x11_display.hpp"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "beeloop/firmware/firefly_chip.hpp"
#include "beeloop/hardware/chip_emulator.hpp"
#include "beeloop/hardware/hardware_error.hpp"
#include "beeloop/hardware/serial_port.hpp"
#include "beeloop/sensors/default_lut.hpp"

extern char** environ;  // NOLINT: POSIX, for posix_spawn

namespace beeloop::hardware {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;
using ::testing::Property;
using ::testing::Throws;
using ::testing::ThrowsMessage;

constexpr int kScreenWidth = 1280;
constexpr int kScreenHeight = 1024;

/// The executable's full path on PATH, or "" when it is not there.
std::string FindOnPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::filesystem::path candidate =
        std::filesystem::path(dir.empty() ? "." : dir) / program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return {};
}

/// Restores an environment variable when it goes out of scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    ::setenv(name, value, 1);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;
  ~ScopedEnv() {
    if (old_) {
      ::setenv(name_, old_->c_str(), 1);
    } else {
      ::unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

Image RandomRgb(int width, int height, std::uint32_t seed) {
  Image image(width, height, 3);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  for (std::size_t i = 0; i < image.size_bytes(); ++i) {
    image.data()[i] = static_cast<std::uint8_t>(byte(rng));
  }
  return image;
}

Image Uniform(int width, int height, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image image(width, height, 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.at(x, y, 0) = r;
      image.at(x, y, 1) = g;
      image.at(x, y, 2) = b;
    }
  }
  return image;
}

/// The whole screen as the server has it.
Image GrabScreen(const std::string& display) {
  X11ScreenSource source(X11ScreenSourceConfig{display, {-1, -1, -1, -1}, true});
  Image screen;
  std::uint64_t generation = 0;
  EXPECT_TRUE(source.Latest(&screen, &generation));
  return screen;
}

/// Compares a screen grab with `frame` scaled into `rect` (nearest neighbour,
/// source index = offset * source size / rect size) and black elsewhere;
/// returns the first few differences and their count.
std::vector<std::string> ScreenDifferences(const Image& screen, const Image& frame,
                                           const PixelRect& rect, int* count) {
  std::vector<std::string> differences;
  *count = 0;
  const auto [rx, ry, rw, rh] = rect;
  for (int y = 0; y < screen.height(); ++y) {
    for (int x = 0; x < screen.width(); ++x) {
      const bool inside = x >= rx && x < rx + rw && y >= ry && y < ry + rh;
      const int sx = inside ? (x - rx) * frame.width() / rw : 0;
      const int sy = inside ? (y - ry) * frame.height() / rh : 0;
      for (int c = 0; c < 3; ++c) {
        const int expected = inside ? frame.at(sx, sy, c) : 0;
        if (screen.at(x, y, c) == expected) continue;
        if (++*count <= 8) {
          differences.push_back("screen (" + std::to_string(x) + ", " + std::to_string(y) +
                                ") channel " + std::to_string(c) + ": expected " +
                                std::to_string(expected) + (inside ? " (source pixel " : "") +
                                (inside ? std::to_string(sx) + ", " + std::to_string(sy) + ")"
                                        : " (outside the rect)") +
                                ", got " + std::to_string(screen.at(x, y, c)));
        }
        break;
      }
    }
  }
  return differences;
}

/// Starts Xvfb on a free display (it writes the number to -displayfd when it
/// accepts connections) and stops it after the test.
class XvfbTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string xvfb = FindOnPath("Xvfb");
    if (xvfb.empty()) GTEST_SKIP() << "Xvfb not installed: apt-get install xvfb";
    const std::string error = StartXvfb(xvfb);
    ASSERT_THAT(error, IsEmpty());
  }

  void TearDown() override {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    for (int i = 0; i < 500; ++i) {  // up to 5 s, then force it
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      ::usleep(10000);
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  /// "" on success, else what went wrong.
  std::string StartXvfb(const std::string& xvfb) {
    int fds[2];
    if (::pipe(fds) != 0) return std::string("pipe: ") + std::strerror(errno);
    ::fcntl(fds[0], F_SETFD, FD_CLOEXEC);  // the write end stays open in Xvfb
    const std::string write_fd = std::to_string(fds[1]);
    const std::string screen =
        std::to_string(kScreenWidth) + "x" + std::to_string(kScreenHeight) + "x24";
    std::vector<std::string> args = {xvfb,   "-displayfd", write_fd, "-screen", "0",
                                     screen, "-nolisten",  "tcp",    "-noreset"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    const int spawned = posix_spawn(&pid_, xvfb.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    if (spawned != 0) {
      ::close(fds[0]);
      pid_ = -1;
      return "cannot start " + xvfb + ": " + std::strerror(spawned);
    }
    std::string number;
    const double deadline = MonotonicSeconds() + 30;
    while (number.empty() || number.back() != '\n') {
      pollfd p{fds[0], POLLIN, 0};
      const int left_ms = static_cast<int>((deadline - MonotonicSeconds()) * 1000);
      if (left_ms <= 0 || ::poll(&p, 1, left_ms) <= 0) break;
      char c = 0;
      if (::read(fds[0], &c, 1) != 1) break;  // Xvfb exited
      number += c;
    }
    ::close(fds[0]);
    if (number.empty() || number.back() != '\n') {
      return "Xvfb did not report a display number within 30 s (got '" + number + "')";
    }
    number.pop_back();
    display_ = ":" + number;
    return {};
  }

  std::string display_;
  pid_t pid_ = -1;
};

struct ScalingCase {
  PixelRect rect;
  bool use_shm;
};

void PrintTo(const ScalingCase& c, std::ostream* os) {
  *os << "rect {" << c.rect[0] << ", " << c.rect[1] << ", " << c.rect[2] << ", " << c.rect[3]
      << "}, " << (c.use_shm ? "MIT-SHM" : "socket");
}

class X11DisplayScalingTest : public XvfbTest, public ::testing::WithParamInterface<ScalingCase> {};

TEST_P(X11DisplayScalingTest, FrameIsReadBackPixelExactInsideTheRectAndBlackOutside) {
  const ScalingCase& param = GetParam();
  X11DisplayConfig config;
  config.display_name = display_;
  config.rect_px = param.rect;
  config.use_shm = param.use_shm;
  X11Display display(config);
  EXPECT_EQ(display.UsesShm(), param.use_shm);
  EXPECT_EQ(display.ScreenRect(), param.rect);  // Xvfb's one output is at (0, 0)

  const Image frame = RandomRgb(64, 64, 7);
  display.Show(frame);
  X11ScreenSource source(X11ScreenSourceConfig{display_, {-1, -1, -1, -1}, param.use_shm});
  EXPECT_EQ(source.UsesShm(), param.use_shm);
  Image screen;
  std::uint64_t generation = 0;
  ASSERT_TRUE(source.Latest(&screen, &generation));
  ASSERT_EQ(screen.width(), kScreenWidth);
  ASSERT_EQ(screen.height(), kScreenHeight);
  ASSERT_EQ(screen.channels(), 3);
  int count = 0;
  EXPECT_THAT(ScreenDifferences(screen, frame, param.rect, &count), IsEmpty());
  EXPECT_EQ(count, 0);
}

INSTANTIATE_TEST_SUITE_P(
    RectsAndTransports, X11DisplayScalingTest,
    ::testing::Values(ScalingCase{{320, 256, 256, 256}, true},   // 4 x 4 screen pixels each
                      ScalingCase{{320, 256, 256, 256}, false},  // the same over the socket
                      ScalingCase{{100, 50, 200, 200}, true},    // 3.125: uneven blocks
                      ScalingCase{{7, 900, 1000, 124}, false},   // stretched, to the edge
                      ScalingCase{{1216, 0, 64, 1024}, true}),   // 1:1 across, 16 down
    [](const ::testing::TestParamInfo<ScalingCase>& test) {
      const PixelRect& r = test.param.rect;
      return std::to_string(r[2]) + "x" + std::to_string(r[3]) + "at" + std::to_string(r[0]) + "_" +
             std::to_string(r[1]) + (test.param.use_shm ? "_shm" : "_socket");
    });

TEST_F(XvfbTest, DefaultRectIsTheLargestCentredSquareOfTheFirstOutput) {
  const std::vector<X11Output> outputs = ListX11Outputs(display_);
  ASSERT_THAT(outputs, Not(IsEmpty()));  // Xvfb has RandR with one output
  EXPECT_TRUE(outputs[0].connected);
  EXPECT_EQ(outputs[0].rect_px, (PixelRect{0, 0, kScreenWidth, kScreenHeight}));

  X11DisplayConfig config;
  config.display_name = display_;
  X11Display display(config);
  EXPECT_EQ(display.OutputName(), outputs[0].name);
  const PixelRect square{(kScreenWidth - kScreenHeight) / 2, 0, kScreenHeight, kScreenHeight};
  EXPECT_EQ(display.ScreenRect(), square);
  EXPECT_THAT(display.Describe(),
              AllOf(HasSubstr(display_), HasSubstr(outputs[0].name), HasSubstr("1024x1024+128+0"),
                    HasSubstr("Present at vblank (vsync)")));

  const Image white = Uniform(2, 2, 255, 255, 255);
  display.Show(white);
  int count = 0;
  EXPECT_THAT(ScreenDifferences(GrabScreen(display_), white, square, &count), IsEmpty());
  EXPECT_EQ(count, 0);
}

TEST_F(XvfbTest, NamedOutputIsUsed) {
  const std::vector<X11Output> outputs = ListX11Outputs(display_);
  ASSERT_THAT(outputs, Not(IsEmpty()));
  X11DisplayConfig config;
  config.display_name = display_;
  config.output = outputs[0].name;
  config.rect_px = {0, 0, 32, 16};
  X11Display display(config);
  EXPECT_EQ(display.OutputName(), outputs[0].name);
  EXPECT_EQ(display.ScreenRect(), (PixelRect{0, 0, 32, 16}));
}

TEST_F(XvfbTest, WindowedModeWithoutAWindowManagerLandsWhereAsked) {
  X11DisplayConfig config;
  config.display_name = display_;
  config.fullscreen = false;
  config.rect_px = {40, 30, 128, 64};
  X11Display display(config);
  EXPECT_EQ(display.ScreenRect(), (PixelRect{40, 30, 128, 64}));
  EXPECT_THAT(display.Describe(), HasSubstr("windowed"));
  const Image frame = RandomRgb(32, 32, 3);
  display.Show(frame);
  int count = 0;
  EXPECT_THAT(ScreenDifferences(GrabScreen(display_), frame, {40, 30, 128, 64}, &count), IsEmpty());
}

TEST_F(XvfbTest, PresentationTimesAreStrictlyIncreasingAndTakenAfterTheServerDrew) {
  X11DisplayConfig config;
  config.display_name = display_;
  X11Display display(config);
  EXPECT_TRUE(std::isnan(display.PresentationTime_s()));
  double previous = -1;
  for (int i = 0; i < 6; ++i) {
    const double before = MonotonicSeconds();
    display.Show(RandomRgb(64, 64, static_cast<std::uint32_t>(i)));
    const double after = MonotonicSeconds();
    const double presented = display.PresentationTime_s();
    EXPECT_GT(presented, previous) << "Show " << i;
    EXPECT_GE(presented, before) << "Show " << i;
    EXPECT_LE(presented, after) << "Show " << i;
    previous = presented;
  }
}

// With vsync every frame goes out on a vertical blank of its own (Xvfb's
// are a timer): the presentation counter (MSC) rises by at least one a
// frame, and the server's timestamps lie on our clock between the call and
// its return. Without vsync, frames go out at once.
TEST_F(XvfbTest, WithVsyncEachFrameIsPresentedOnItsOwnVblank) {
  for (const bool vsync : {true, false}) {
    SCOPED_TRACE(vsync ? "vsync" : "no vsync");
    X11DisplayConfig config;
    config.display_name = display_;
    config.vsync = vsync;
    X11Display display(config);
    std::uint64_t previous_msc = 0;
    std::vector<double> intervals;
    double previous = std::nan("");
    for (int i = 0; i < 8; ++i) {
      const double before = MonotonicSeconds();
      display.Show(RandomRgb(64, 64, static_cast<std::uint32_t>(i)));
      const double after = MonotonicSeconds();
      const double presented = display.PresentationTime_s();
      EXPECT_GE(presented, before - 1e-6);  // UST has microsecond resolution
      EXPECT_LE(presented, after + 1e-6);
      if (vsync && i > 0) {
        EXPECT_GT(display.PresentedMsc(), previous_msc);
      }
      previous_msc = display.PresentedMsc();
      if (i > 0) intervals.push_back(presented - previous);
      previous = presented;
    }
    std::sort(intervals.begin(), intervals.end());
    std::cerr << (vsync ? "vsync" : "async") << " median interval between presentations "
              << 1e3 * intervals[intervals.size() / 2] << " ms\n";
  }
}

TEST_F(XvfbTest, IdenticalShowLeavesLatestFalseAndANewFrameStartsAGeneration) {
  X11DisplayConfig config;
  config.display_name = display_;
  config.rect_px = {10, 20, 128, 128};
  X11Display display(config);
  const Image first = RandomRgb(64, 64, 1);
  display.Show(first);
  X11ScreenSource source(display);
  EXPECT_EQ(source.rect_px(), (PixelRect{10, 20, 128, 128}));

  Image seen;
  std::uint64_t generation = 0;
  ASSERT_TRUE(source.Latest(&seen, &generation));
  EXPECT_EQ(generation, 1u);
  ASSERT_EQ(seen.width(), 128);
  ASSERT_EQ(seen.height(), 128);
  EXPECT_EQ(seen.at(127, 127, 1), first.at(63, 63, 1));  // 2 x 2 blocks

  display.Show(first);
  Image untouched = Uniform(3, 3, 9, 9, 9);
  EXPECT_FALSE(source.Latest(&untouched, &generation));
  EXPECT_EQ(generation, 1u);
  EXPECT_EQ(untouched.width(), 3);
  EXPECT_EQ(untouched.at(0, 0, 0), 9);

  std::uint64_t newcomer = 0;  // a second reader that has seen nothing yet gets the frame
  EXPECT_TRUE(source.Latest(&untouched, &newcomer));
  EXPECT_EQ(newcomer, 1u);
  EXPECT_EQ(untouched.width(), 128);

  const Image second = RandomRgb(64, 64, 2);
  display.Show(second);
  ASSERT_TRUE(source.Latest(&seen, &generation));
  EXPECT_EQ(generation, 2u);
  int count = 0;
  EXPECT_THAT(ScreenDifferences(seen, second, {0, 0, 128, 128}, &count), IsEmpty());
}

TEST_F(XvfbTest, SourceReadsFromAnotherThreadWhileTheDisplayDraws) {
  X11DisplayConfig config;
  config.display_name = display_;
  config.rect_px = {0, 0, 64, 64};
  X11Display display(config);
  display.Show(Uniform(1, 1, 0, 0, 1));
  X11ScreenSource source(display);
  std::atomic<bool> stop{false};
  std::uint64_t generation = 0;
  std::thread reader([&] {  // the emulated board's thread
    Image seen;
    do {
      source.Latest(&seen, &generation);
    } while (!stop.load());
  });
  for (int i = 1; i <= 30; ++i) {
    display.Show(Uniform(1, 1, static_cast<std::uint8_t>(i), 0, 1));
  }
  stop = true;
  reader.join();
  EXPECT_GE(generation, 1u);
  Image last;
  std::uint64_t fresh = 0;  // the reader may have seen the last frame already
  ASSERT_TRUE(source.Latest(&last, &fresh));
  ASSERT_EQ(last.width(), 64);
  EXPECT_EQ(last.at(63, 63, 0), 30);
  EXPECT_EQ(last.at(0, 0, 2), 1);
}

/// A 64 x 64 unbinned frame read by the chip layer from an emulated chip
/// looking at `source`.
std::vector<std::uint8_t> ReadChip(const IrradianceSource* source, std::uint64_t* faults) {
  const firmware::ChipMode region = firmware::CentredSquareMode(64, 1, 1);
  ChipEmulatorConfig config;
  config.lut = sensors::SharedDefaultLut();
  config.optics = {region.first_row, region.first_col, region.rows, region.cols};
  ChipEmulator chip(config, source);
  firmware::FireflyChip driver(chip);
  driver.Init();
  std::vector<std::uint8_t> frame(64 * 64);
  EXPECT_EQ(driver.SetMode(region), firmware::ChipStatus::kOk);
  EXPECT_EQ(driver.ReadFrame(frame.data(), frame.size()), firmware::ChipStatus::kOk);
  *faults = chip.faults().total();
  return frame;
}

TEST_F(XvfbTest, TheEmulatedChipSeesOnTheScreenWhatItSeesOnTheOffscreenDisplay) {
  // 64 x 64 shown 4x onto the screen, read back at 256 x 256: the optics'
  // integer mapping picks one screen pixel of each 4 x 4 block, the source pixel.
  const Image frame = RandomRgb(64, 64, 11);
  X11DisplayConfig config;
  config.display_name = display_;
  config.rect_px = {300, 200, 256, 256};
  X11Display display(config);
  display.Show(frame);
  const X11ScreenSource screen(display);
  OffscreenDisplay offscreen;
  offscreen.Show(frame);

  std::uint64_t screen_faults = 1, offscreen_faults = 1;
  const std::vector<std::uint8_t> seen_on_screen = ReadChip(&screen, &screen_faults);
  const std::vector<std::uint8_t> seen_offscreen = ReadChip(&offscreen, &offscreen_faults);
  EXPECT_EQ(seen_on_screen, seen_offscreen);
  EXPECT_GT(std::set<std::uint8_t>(seen_on_screen.begin(), seen_on_screen.end()).size(), 20u)
      << "a random frame should give many codes";
  EXPECT_EQ(screen_faults, 0u);
  EXPECT_EQ(offscreen_faults, 0u);
}

TEST_F(XvfbTest, UnknownOutputListsTheOutputsThatExist) {
  const std::vector<X11Output> outputs = ListX11Outputs(display_);
  ASSERT_THAT(outputs, Not(IsEmpty()));
  X11DisplayConfig config;
  config.display_name = display_;
  config.output = "HDMI-9";
  auto matcher =
      AllOf(HasSubstr("X display '" + display_ + "' has no XRandR output 'HDMI-9'"),
            HasSubstr("its outputs: " + outputs[0].name + " (connected, 1280x1024+0+0)"));
  EXPECT_THAT([&] { X11Display unused(config); }, ThrowsMessage<HardwareError>(matcher));
  EXPECT_THAT(
      [&] { X11Display unused(config); },
      Throws<HardwareError>(Property(&HardwareError::kind, HardwareError::Kind::kNoDevice)));
}

TEST_F(XvfbTest, RectThatDoesNotFitTheOutputIsRefused) {
  X11DisplayConfig config;
  config.display_name = display_;
  config.rect_px = {1200, 0, 200, 200};
  EXPECT_THAT(
      [&] { X11Display unused(config); },
      ThrowsMessage<std::invalid_argument>(
          AllOf(HasSubstr("rect_px {1200, 0, 200, 200} does not fit"), HasSubstr("1280 x 1024"))));
  EXPECT_THAT(
      [&] {
        X11ScreenSource unused(X11ScreenSourceConfig{display_, {0, 1000, 10, 25}, true});
      },
      ThrowsMessage<std::invalid_argument>(HasSubstr("does not fit the root window")));
}

TEST_F(XvfbTest, ShowRefusesAFrameThatIsNotRgb) {
  X11DisplayConfig config;
  config.display_name = display_;
  X11Display display(config);
  EXPECT_THAT([&] { display.Show(Image(8, 8, 1)); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("expected a non-empty RGB image")));
  EXPECT_THAT([&] { display.Show(Image()); }, Throws<std::invalid_argument>());
}

TEST(X11DisplayErrorTest, MissingDisplayIsNamedWithWhereTheNameCameFrom) {
  X11DisplayConfig config;
  config.display_name = ":987";
  EXPECT_THAT([&] { X11Display unused(config); },
              ThrowsMessage<HardwareError>(
                  AllOf(HasSubstr("cannot open X display ':987' (from display_name)"),
                        HasSubstr("is an X server running there"), HasSubstr("(Xvfb for tests)"))));
  EXPECT_THAT(
      [&] { X11Display unused(config); },
      Throws<HardwareError>(Property(&HardwareError::kind, HardwareError::Kind::kNoDevice)));

  const ScopedEnv display_env("DISPLAY", ":987");
  EXPECT_THAT(
      [] { X11Display unused(X11DisplayConfig{}); },
      ThrowsMessage<HardwareError>(HasSubstr("cannot open X display ':987' (from DISPLAY)")));
  EXPECT_THAT(
      [] { X11ScreenSource unused(X11ScreenSourceConfig{}); },
      ThrowsMessage<HardwareError>(HasSubstr("cannot open X display ':987' (from DISPLAY)")));
  EXPECT_THAT([] { (void)ListX11Outputs(""); },
              ThrowsMessage<HardwareError>(HasSubstr("cannot open X display ':987'")));
}

TEST(X11DisplayErrorTest, NoDisplayAtAllSaysDisplayIsUnset) {
  const ScopedEnv display_env("DISPLAY", "");
  EXPECT_THAT([] { X11Display unused(X11DisplayConfig{}); },
              ThrowsMessage<HardwareError>(HasSubstr("DISPLAY is not set")));
}

TEST(NearestSourceIndexTest, ScreenPixelsTakeTheSourcePixelTheyFallIn) {
  // 64 source pixels onto 200 screen pixels: pixel k covers [k * 3.125, (k + 1) * 3.125).
  EXPECT_EQ(NearestSourceIndex(0, 200, 64), 0);
  EXPECT_EQ(NearestSourceIndex(3, 200, 64), 0);
  EXPECT_EQ(NearestSourceIndex(4, 200, 64), 1);
  EXPECT_EQ(NearestSourceIndex(199, 200, 64), 63);
  EXPECT_EQ(NearestSourceIndex(5, 10, 20), 10);  // shrinking skips pixels
}

}  // namespace
}  // namespace beeloop::hardware
