#include "beeloop/sensors/default_lut.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "beeloop/sensors/intensity_lut.hpp"
#include "beeloop/sensors/synthetic_response.hpp"

namespace beeloop::sensors {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

// The build made this file with beeloop-calibrate (target beeloop_default_lut).
TEST(DefaultLut, IsTheSyntheticModelOnItsCalibrationGrid) {
  const IntensityLut lut = IntensityLut::Load(FindLut());
  EXPECT_THAT(lut.provenance(), HasSubstr("SYNTHETIC"));
  EXPECT_EQ(lut.sample_count(), 17576u);
  const SyntheticResponseModel model;
  const auto levels = CalibrationLevels(kDefaultCalibrationStepCodes);
  for (const std::uint8_t r : levels) {
    for (const std::uint8_t g : levels) {
      for (const std::uint8_t b : levels) {
        ASSERT_EQ(lut.RawAt(r, g, b), QuantizeResponse(model.ResponseCodes(r, g, b)));
      }
    }
  }
  // Between grid points a colour takes its nearest level per channel on an
  // axis-aligned grid: (13, 26, 47) -> (10, 31, 51).
  EXPECT_EQ(lut.RawAt(13, 26, 47), QuantizeResponse(model.ResponseCodes(10, 31, 51)));
}

TEST(DefaultLut, RampsAreMonotonicAndDifferByColour) {
  const IntensityLut lut = IntensityLut::Load(FindLut());
  for (int v = 1; v < 256; ++v) {
    const auto c = static_cast<std::uint8_t>(v), p = static_cast<std::uint8_t>(v - 1);
    EXPECT_GE(lut.RawAt(c, c, c), lut.RawAt(p, p, p));
    EXPECT_GE(lut.RawAt(c, 0, 0), lut.RawAt(p, 0, 0));
    EXPECT_GE(lut.RawAt(0, c, 0), lut.RawAt(0, p, 0));
    EXPECT_GE(lut.RawAt(0, 0, c), lut.RawAt(0, 0, p));
  }
  EXPECT_GT(lut.ResponseAt(255, 255, 255), lut.ResponseAt(0, 255, 0));
  EXPECT_GT(lut.ResponseAt(0, 255, 0), lut.ResponseAt(255, 0, 0));
  EXPECT_GT(lut.ResponseAt(255, 0, 0), lut.ResponseAt(0, 0, 255) + 30.0);
}

TEST(DefaultLut, NotFoundListsThePathsSearched) {
  EXPECT_THAT([] { (void)FindLut("no_such_table.lut"); },
              ThrowsMessage<std::runtime_error>(AllOf(HasSubstr("no_such_table.lut' not found"),
                                                      HasSubstr("share/beeloop/luts"))));
}

TEST(DefaultLut, DataFolderVariableComesFirst) {
  ::setenv("BEELOOP_DATA_DIR", "/tmp/beeloop_data_dir_test", 1);
  const auto paths = LutSearchPaths();
  ::unsetenv("BEELOOP_DATA_DIR");
  ASSERT_FALSE(paths.empty());
  EXPECT_EQ(paths.front(), "/tmp/beeloop_data_dir_test/luts");
  // Unset, the first folder is the one beside this library (the build tree here).
  EXPECT_EQ(LutSearchPaths().front().filename(), "luts");
  EXPECT_NE(LutSearchPaths().front(), "/tmp/beeloop_data_dir_test/luts");
}

TEST(DefaultLut, RetiredLutVariableIsAnErrorNamingTheDataFolderVariable) {
  ::setenv("BEELOOP_LUT_DIR", "/tmp/beeloop_lut_dir_test", 1);
  EXPECT_THAT([] { (void)LutSearchPaths(); },
              ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("BEELOOP_LUT_DIR is no longer read"),
                        HasSubstr("BEELOOP_DATA_DIR"), HasSubstr("/tmp/beeloop_lut_dir_test"))));
  EXPECT_THAT([] { (void)FindLut(); },
              ThrowsMessage<std::runtime_error>(HasSubstr("BEELOOP_DATA_DIR")));
  ::unsetenv("BEELOOP_LUT_DIR");
  EXPECT_NO_THROW((void)LutSearchPaths());
}

}  // namespace
}  // namespace beeloop::sensors
