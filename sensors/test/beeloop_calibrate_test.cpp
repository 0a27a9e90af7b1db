// Runs the beeloop-calibrate executable the way a researcher would.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <utility>

#include "beeloop/sensors/intensity_lut.hpp"
#include "beeloop/sensors/synthetic_response.hpp"
#include "beeloop/testing/run_command.hpp"
#include "beeloop/testing/temp_dir.hpp"

namespace beeloop::sensors {
namespace {

using ::testing::HasSubstr;

class CalibrateTool : public ::testing::Test {
 protected:
  // Exit code of the tool; its stderr is left in stderr_.
  int Run(const std::string& args) {
    auto [code, err] =
        testing::RunCommand(BEELOOP_CALIBRATE_EXE, args, testing::Capture::kStderr);
    stderr_ = std::move(err);
    return code;
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  const testing::TempDir dir_{"calibrate"};
  std::string stderr_;
};

TEST_F(CalibrateTool, SyntheticSamplesThenBuildLut) {
  ASSERT_EQ(Run("synthetic-samples -o " + Path("s.csv") + " --step 51"), 0) << stderr_;
  ASSERT_EQ(Run("build-lut " + Path("s.csv") + " -o " + Path("t.lut") + " --provenance test"), 0)
      << stderr_;
  const IntensityLut lut = IntensityLut::Load(Path("t.lut"));
  EXPECT_EQ(lut.sample_count(), 216u);  // 6 levels: 0, 51, ..., 255
  EXPECT_THAT(lut.provenance(), HasSubstr("test; built by beeloop-calibrate build-lut"));
  const SyntheticResponseModel model;
  EXPECT_EQ(lut.RawAt(51, 102, 255), QuantizeResponse(model.ResponseCodes(51, 102, 255)));
  EXPECT_EQ(lut.RawAt(60, 100, 240), QuantizeResponse(model.ResponseCodes(51, 102, 255)));
}

TEST_F(CalibrateTool, BadCsvGivesFileLineAndExitCode2) {
  std::ofstream(Path("bad.csv")) << "r,g,b,response\n1,2,3,4\n1,2,300,5\n";
  EXPECT_EQ(Run("build-lut " + Path("bad.csv") + " -o " + Path("x.lut")), 2);
  EXPECT_THAT(stderr_, HasSubstr(Path("bad.csv") + ":3: column 'b'"));
  EXPECT_FALSE(std::filesystem::exists(Path("x.lut")));
  EXPECT_EQ(Run("build-lut " + Path("missing.csv") + " -o " + Path("x.lut")), 2);
  EXPECT_THAT(stderr_, HasSubstr("cannot open"));
}

TEST_F(CalibrateTool, UsageErrorsGiveExitCode2) {
  EXPECT_EQ(Run(""), 2);
  EXPECT_EQ(Run("build-lut"), 2);
  EXPECT_EQ(Run("synthetic-samples -o " + Path("s.csv") + " --step 0.5"), 2);
  EXPECT_THAT(stderr_, HasSubstr("[1, 255]"));
  EXPECT_EQ(Run("--help"), 0);
}

TEST_F(CalibrateTool, PlotLutDrawsFourColouredRamps) {
  ASSERT_EQ(Run("synthetic-samples -o " + Path("s.csv") + " --step 85"), 0) << stderr_;
  ASSERT_EQ(Run("build-lut " + Path("s.csv") + " -o " + Path("t.lut")), 0) << stderr_;
  ASSERT_EQ(Run("plot-lut " + Path("t.lut") + " -o " + Path("p.png")), 0) << stderr_;
  const cv::Mat img = cv::imread(Path("p.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 960);
  EXPECT_EQ(img.rows, 640);
  int red = 0, green = 0, blue = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      red += p[2] > 180 && p[1] < 90 && p[0] < 90;
      green += p[1] > 140 && p[2] < 90 && p[0] < 90;
      blue += p[0] > 180 && p[2] < 90;
    }
  }
  EXPECT_GT(red, 300);
  EXPECT_GT(green, 300);
  EXPECT_GT(blue, 300);
}

TEST_F(CalibrateTool, PlotOfCorruptLutGivesExitCode2) {
  std::ofstream(Path("junk.lut")) << "not a lut";
  EXPECT_EQ(Run("plot-lut " + Path("junk.lut") + " -o " + Path("p.png")), 2);
  EXPECT_THAT(stderr_, HasSubstr("truncated"));
}

}  // namespace
}  // namespace beeloop::sensors
