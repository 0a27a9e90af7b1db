#include "beeloop/sensors/calibration_csv.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

namespace beeloop::sensors {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Property;
using ::testing::Throws;
using ::testing::ThrowsMessage;

std::vector<CalibrationSample> Parse(const std::string& text) {
  std::istringstream in(text);
  return ParseCalibrationCsv(in, "samples.csv");
}

TEST(CalibrationCsv, ParsesRowsAndCrlf) {
  const auto samples = Parse("r,g,b,response\r\n0,0,0,12.5\r\n255,10,3,200\r\n");
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[1].r, 255);
  EXPECT_EQ(samples[1].g, 10);
  EXPECT_EQ(samples[1].b, 3);
  EXPECT_DOUBLE_EQ(samples[0].response_codes, 12.5);
  EXPECT_EQ(Parse("r,g,b,response\n1,2,3,4").size(), 1u);  // no final newline
}

TEST(CalibrationCsv, WriteThenParseRoundTripsExactly) {
  const std::vector<CalibrationSample> samples = {
      {1, 2, 3, 0.1 + 0.2}, {4, 5, 6, 254.99999999999997}, {7, 8, 9, 0.0}};
  std::ostringstream out;
  WriteCalibrationCsv(out, samples);
  const auto parsed = Parse(out.str());
  ASSERT_EQ(parsed.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(parsed[i].response_codes, samples[i].response_codes);
    EXPECT_EQ(parsed[i].b, samples[i].b);
  }
}

struct BadCase {
  const char* text;
  std::size_t line;
  const char* message;
};

TEST(CalibrationCsv, ErrorsNameFileLineAndProblem) {
  const BadCase cases[] = {
      {"", 1, "found an empty file"},
      {"red,green,blue,response\n1,2,3,4\n", 1, "expected the header 'r,g,b,response'"},
      {"r,g,b,response\n", 2, "at least one sample"},
      {"r,g,b,response\n1,2,3,4\n1,2,3\n", 3, "expected 4 fields"},
      {"r,g,b,response\n1,2,3,4,5\n", 2, "found 5"},
      {"r,g,b,response\n1,2,3,4\n0,256,0,4\n", 3,
       "column 'g': expected an integer 0..255, found '256'"},
      {"r,g,b,response\n-1,0,0,4\n", 2, "column 'r'"},
      {"r,g,b,response\n1, 2,3,4\n", 2, "found ' 2'"},
      {"r,g,b,response\n1,2,x,4\n", 2, "column 'b'"},
      {"r,g,b,response\n1,2,3,\n", 2, "column 'response': expected a number in [0, 255]"},
      {"r,g,b,response\n1,2,3,255.5\n", 2, "found '255.5'"},
      {"r,g,b,response\n1,2,3,nan\n", 2, "found 'nan'"},
      {"r,g,b,response\n1,2,3,4abc\n", 2, "found '4abc'"},
      {"r,g,b,response\n1,2,3,4\n\n5,6,7,8\n", 3, "empty line"},
      {"r,g,b,response\n1,2,3,4\n9,9,9,1\n1,2,3,5\n", 4,
       "duplicate colour (1, 2, 3), first given on line 2"},
      {"# device: x\n", 2, "found the end of the file"},
      {"#device: x\nr,g,b,response\n1,2,3,4\n", 1, "expected a metadata line '# key: value'"},
      {"# Device: x\nr,g,b,response\n1,2,3,4\n", 1, "found '# Device: x'"},
      {"#\nr,g,b,response\n1,2,3,4\n", 1, "expected a metadata line"},
      {"# a: 1\n# a: 2\nr,g,b,response\n1,2,3,4\n", 2, "metadata key 'a' given twice"},
      {"r,g,b,response\n# a: 1\n1,2,3,4\n", 2, "expected 4 fields"},
      // What Add() refuses, the parser refuses: the fuzzer's "\r\r" ending
      // lost one '\r' on the way through WriteCalibrationCsv().
      {"# dev: /dev/t\r\r\nr,g,b,response\n1,2,3,4\n", 1,
       "metadata key 'dev': expected a value of printable text, found control byte 0x0d at "
       "column 14"},
      {"# a: b\tc\nr,g,b,response\n1,2,3,4\n", 1, "found control byte 0x09 at column 7"},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.text);
    const auto parse = [&] { (void)Parse(c.text); };
    EXPECT_THAT(parse, ThrowsMessage<CalibrationCsvError>(
                           AllOf(HasSubstr("samples.csv:" + std::to_string(c.line) + ": "),
                                 HasSubstr(c.message))));
    EXPECT_THAT(parse, Throws<CalibrationCsvError>(Property(&CalibrationCsvError::line, c.line)));
  }
}

TEST(CalibrationCsv, MetadataLinesRoundTripBeforeTheHeader) {
  CalibrationMetadata metadata;
  metadata.Add("captured_utc", "2026-12-15T14:00:00Z");
  metadata.Add("sensor_mode", "bin 8x8, rows 32+64, cols 96+64");
  const std::vector<CalibrationSample> samples = {{1, 2, 3, 4.5}};
  std::ostringstream out;
  WriteCalibrationCsv(out, samples, metadata);
  EXPECT_EQ(out.str(),
            "# captured_utc: 2026-12-15T14:00:00Z\n# sensor_mode: bin 8x8, rows 32+64, cols "
            "96+64\nr,g,b,response\n1,2,3,4.5\n");
  std::istringstream in(out.str());
  CalibrationMetadata parsed;
  const auto rows = ParseCalibrationCsv(in, "samples.csv", &parsed);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(parsed.entries, metadata.entries);
  ASSERT_NE(parsed.Find("sensor_mode"), nullptr);
  EXPECT_EQ(*parsed.Find("sensor_mode"), "bin 8x8, rows 32+64, cols 96+64");
  EXPECT_EQ(parsed.Find("device"), nullptr);
  EXPECT_THROW(metadata.Add("sensor_mode", "again"), std::invalid_argument);
  EXPECT_THROW(metadata.Add("Bad Key", "x"), std::invalid_argument);
  EXPECT_THROW(metadata.Add("note", "two\nlines"), std::invalid_argument);
}

TEST(CalibrationCsv, MissingFileIsAClearError) {
  EXPECT_THAT(
      [] { (void)ReadCalibrationCsv("/nonexistent/samples.csv"); },
      ThrowsMessage<std::runtime_error>(HasSubstr("cannot open '/nonexistent/samples.csv'")));
}

}  // namespace
}  // namespace beeloop::sensors
