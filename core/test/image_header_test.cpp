#include "beeloop/core/image_header.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <array>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "beeloop/testing/temp_dir.hpp"

namespace beeloop {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

const std::filesystem::path& TempDir() {
  static const testing::TempDir dir("image_header_test");
  return dir.path();
}

std::filesystem::path WriteBytes(const std::string& name, const std::string& bytes) {
  return testing::WriteFile(TempDir() / name, bytes);
}

ImageHeader Parse(const std::string& bytes) {
  std::istringstream in(bytes);
  return ParseImageHeader(in);
}

// CRC-32 as PNG chunks use it (ISO 3309), written here rather than taken from
// the code under test.
std::uint32_t Crc32(const std::string& bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

std::string Be32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}

std::string PngChunk(const std::string& type, const std::string& data) {
  return Be32(static_cast<std::uint32_t>(data.size())) + type + data + Be32(Crc32(type + data));
}

/// A well-formed PNG whose IHDR declares width x height (8-bit grey) and whose
/// IDAT holds one short, valid zlib stream: a decoder would allocate the full
/// declared image before finding the data short. This is the shape of a
/// decompression bomb; the size must be refused from the header alone.
std::string BombPng(std::uint32_t width, std::uint32_t height) {
  std::string ihdr = Be32(width) + Be32(height);
  ihdr +=
      std::string("\x08\x00\x00\x00\x00", 5);  // depth 8, grey, deflate, no filter, no interlace
  // zlib header 78 01, one final stored block of 1 byte (filter type 0), Adler-32 of it.
  const std::string idat("\x78\x01\x01\x01\x00\xFE\xFF\x00\x00\x01\x00\x01", 12);
  return std::string("\x89PNG\r\n\x1a\n", 8) + PngChunk("IHDR", ihdr) + PngChunk("IDAT", idat) +
         PngChunk("IEND", "");
}

std::string Encode(const std::string& ext, const cv::Mat& m) {
  std::vector<std::uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(ext, m, bytes)) << ext;
  return {bytes.begin(), bytes.end()};
}

// OpenCV's encoders are independent of the header reader: every format it
// writes must read back at the size it was written, and decode to that size.
TEST(ImageHeaderTest, SizesMatchWhatOpenCvWrites) {
  struct Format {
    const char* ext;
    const char* name;
    int type;
  };
  const Format formats[] = {
      {".png", "PNG", CV_8UC3},   {".png", "PNG", CV_16UC1},  {".jpg", "JPEG", CV_8UC3},
      {".jpg", "JPEG", CV_8UC1},  {".bmp", "BMP", CV_8UC3},   {".pgm", "PNM", CV_8UC1},
      {".ppm", "PNM", CV_8UC3},   {".pbm", "PNM", CV_8UC1},   {".pam", "PAM", CV_8UC3},
      {".pfm", "PFM", CV_32FC3},  {".tiff", "TIFF", CV_8UC3}, {".tiff", "TIFF", CV_16UC1},
      {".webp", "WebP", CV_8UC3},
  };
  const std::array<std::pair<int, int>, 4> sizes{{{1, 1}, {37, 5}, {300, 211}, {5, 1000}}};
  for (const Format& f : formats) {
    if (!cv::haveImageWriter(f.ext)) continue;  // WebP and TIFF are optional in OpenCV builds
    for (const auto& [w, h] : sizes) {
      cv::Mat m(h, w, f.type);
      cv::randu(m, 0, 200);
      const std::string bytes = Encode(f.ext, m);
      const ImageHeader header = Parse(bytes);
      EXPECT_EQ(header.format, f.name) << f.ext;
      EXPECT_EQ(header.width, static_cast<std::uint64_t>(w)) << f.ext << " " << w << "x" << h;
      EXPECT_EQ(header.height, static_cast<std::uint64_t>(h)) << f.ext << " " << w << "x" << h;
      const auto path = WriteBytes("roundtrip" + std::string(f.ext), bytes);
      const ImageHeader checked = CheckImageFile(path);
      const cv::Mat decoded = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(decoded.empty()) << f.ext;
      EXPECT_NO_THROW(CheckDecodedSize(checked, decoded.cols, decoded.rows, path));
    }
  }
}

TEST(ImageHeaderTest, JpegSizeIsFoundPastLargeSegments) {
  cv::Mat m(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  std::string bytes = Encode(".jpg", m);
  // An APP1 segment of 65000 bytes (an EXIF thumbnail's size) right after SOI.
  std::string app1("\xFF\xE1", 2);
  app1 += static_cast<char>(65000 >> 8);
  app1 += static_cast<char>(65000 & 0xFF);
  app1 += std::string(65000 - 2, 'x');
  bytes.insert(2, app1);
  std::vector<std::uint8_t> raw(bytes.begin(), bytes.end());
  ASSERT_EQ(cv::imdecode(raw, cv::IMREAD_COLOR).cols, 64);  // still a JPEG to OpenCV
  const ImageHeader h = Parse(bytes);
  EXPECT_EQ(h.width, 64u);
  EXPECT_EQ(h.height, 48u);
}

TEST(ImageHeaderTest, DecompressionBombIsRefusedBeforeDecoding) {
  const auto path = WriteBytes("bomb.png", BombPng(20000, 20000));
  EXPECT_LT(std::filesystem::file_size(path), 100u);
  EXPECT_THAT([&] { (void)CheckImageFile(path); },
              ThrowsMessage<ImageError>(AllOf(HasSubstr("bomb.png"), HasSubstr("20000x20000"),
                                              HasSubstr(std::to_string(kMaxImagePixels)),
                                              HasSubstr("before decoding"))));
  // The header itself is sound: with a larger cap it is accepted as declared.
  const ImageHeader h = CheckImageFile(path, 400'000'000);
  EXPECT_EQ(h.format, "PNG");
  EXPECT_EQ(h.width, 20000u);
  EXPECT_EQ(h.height, 20000u);
  // Exactly at the cap passes, one pixel over does not.
  const auto at_cap = WriteBytes("at_cap.png", BombPng(8192, 8192));
  EXPECT_EQ(CheckImageFile(at_cap).Pixels(), kMaxImagePixels);
  EXPECT_THROW((void)CheckImageFile(at_cap, kMaxImagePixels - 1), ImageError);
  // ImageError is input error: the CLIs map ConfigError to exit code 2.
  EXPECT_THROW((void)CheckImageFile(path), ConfigError);
}

TEST(ImageHeaderTest, MalformedHeadersAreRefusedWithAReason) {
  const std::string png = BombPng(10, 10);
  EXPECT_THAT([&] { (void)Parse(png.substr(0, 20)); },
              ThrowsMessage<ImageError>(HasSubstr("ends inside the header")));
  EXPECT_THAT([&] { (void)Parse(BombPng(0, 10)); }, ThrowsMessage<ImageError>(HasSubstr("0x10")));
  EXPECT_THAT([&] { (void)Parse(BombPng(0x80000000u, 1)); },
              ThrowsMessage<ImageError>(HasSubstr("below 2^31")));
  EXPECT_THAT([&] { (void)Parse("GIF89a\x01\x00\x01\x00"); },
              ThrowsMessage<ImageError>(
                  AllOf(HasSubstr("expected a PNG, JPEG"), HasSubstr("47 49 46 38"))));
  EXPECT_THAT([&] { (void)Parse(""); }, ThrowsMessage<ImageError>(HasSubstr("empty")));
  EXPECT_THAT([&] { (void)Parse("P5\n# comment\nabc 4\n255\n"); },
              ThrowsMessage<ImageError>(HasSubstr("found 'abc'")));
  EXPECT_EQ(Parse("P5\n# a comment\n  12 # another\n 7\n255\n").width, 12u);
  EXPECT_THAT([&] { (void)Parse(std::string("\xFF\xD8\xFF\xDA\x00\x02", 6)); },
              ThrowsMessage<ImageError>(HasSubstr("frame header (SOF)")));
  // A JPEG whose segments never end in a frame header is searched only so far.
  std::string endless("\xFF\xD8", 2);
  for (int i = 0; i < 300; ++i)
    endless += std::string("\xFF\xE2\xFF\xFF", 4) + std::string(65533, 0);
  EXPECT_THAT([&] { (void)Parse(endless); },
              ThrowsMessage<ImageError>(HasSubstr("no image size in the first")));
}

TEST(ImageHeaderTest, DecodedSizeMustMatchTheHeader) {
  const ImageHeader h{"JPEG", 64, 48};
  EXPECT_NO_THROW(CheckDecodedSize(h, 64, 48, "a.jpg"));
  EXPECT_NO_THROW(CheckDecodedSize(h, 48, 64, "a.jpg"));  // EXIF orientation
  EXPECT_THAT([&] { CheckDecodedSize(h, 64, 47, "a.jpg"); },
              ThrowsMessage<ImageError>(
                  AllOf(HasSubstr("a.jpg"), HasSubstr("64x48"), HasSubstr("decodes to 64x47"))));
}

TEST(ImageHeaderTest, OnlyRegularFilesAreOpened) {
  const auto fifo = TempDir() / "fifo.png";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Returns (instead of blocking in open) with the reason.
  EXPECT_THAT([&] { (void)CheckImageFile(fifo); }, ThrowsMessage<ImageError>(HasSubstr("FIFO")));
  EXPECT_THAT([&] { (void)CheckImageFile(TempDir()); },
              ThrowsMessage<ImageError>(HasSubstr("directory")));
  EXPECT_THAT(
      [&] { (void)CheckImageFile(TempDir() / "missing.png"); },
      ThrowsMessage<ImageError>(AllOf(HasSubstr("missing.png"), HasSubstr("no such file"))));
}

}  // namespace
}  // namespace beeloop
