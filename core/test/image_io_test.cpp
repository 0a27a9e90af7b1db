// image_io (core/image_io) against OpenCV's imgcodecs, the decoder it replaces
// at start-up: every PNG colour type and bit depth, interlaced, palettes with
// transparency, 16-bit grey kept or reduced, decoded for each Decode mode,
// must give cv::imread's pixels exactly; other formats go through the lazily
// loaded module and must too; EncodePng's files decode (by OpenCV) to the
// matrix encoded.

#include "image_io.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <tuple>
#include <vector>

namespace beeloop::image_io {
namespace {

namespace fs = std::filesystem;

class ImageIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("beeloop_image_io_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

/// Pixels that change in every row, column and channel (and use the high byte
/// of 16-bit samples), so that a channel swap, a shift or a dropped byte shows.
cv::Mat Pattern(int depth, int channels, int w = 37, int h = 23) {
  cv::Mat m(h, w, CV_MAKETYPE(depth, channels));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < channels; ++c) {
        const int v = (x * 7 + y * 13 + c * 71) % 256;
        if (depth == CV_8U) {
          m.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(v);
        } else {
          m.ptr<std::uint16_t>(y)[x * channels + c] = static_cast<std::uint16_t>(v * 257 + x);
        }
      }
    }
  }
  return m;
}

/// A PNG that cv::imwrite cannot make: libpng writes `rows` (already packed
/// for `bit_depth`) with the given colour type, optional palette and tRNS.
void WriteRawPng(const fs::path& file, int w, int h, int bit_depth, int colour_type,
                 const std::vector<std::vector<std::uint8_t>>& rows, bool interlaced,
                 const std::vector<png_color>& palette = {},
                 const std::vector<std::uint8_t>& trns = {}) {
  FILE* f = std::fopen(file.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep> pointers;
  for (const auto& r : rows) pointers.push_back(const_cast<png_bytep>(r.data()));
  if (setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    FAIL() << "libpng could not write " << file;
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(w), static_cast<png_uint_32>(h), bit_depth,
               colour_type, interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!palette.empty()) {
    png_set_PLTE(png, info, palette.data(), static_cast<int>(palette.size()));
  }
  if (!trns.empty()) {
    png_set_tRNS(png, info, trns.data(), static_cast<int>(trns.size()), nullptr);
  }
  png_write_info(png, info);
  png_write_image(png, pointers.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
}

/// Rows of `w` samples of `bits` bits (grey or palette index), MSB first.
std::vector<std::vector<std::uint8_t>> PackedRows(int w, int h, int bits, int levels) {
  std::vector<std::vector<std::uint8_t>> rows;
  for (int y = 0; y < h; ++y) {
    std::vector<std::uint8_t> row(static_cast<std::size_t>((w * bits + 7) / 8), 0);
    for (int x = 0; x < w; ++x) {
      const int v = (x + 3 * y) % levels;
      const int bit = x * bits;
      row[static_cast<std::size_t>(bit / 8)] |=
          static_cast<std::uint8_t>(v << (8 - bits - bit % 8));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

void ExpectSameAsImread(const fs::path& file) {
  for (const auto& [decode, flags, name] :
       {std::tuple{Decode::kBgr8, int{cv::IMREAD_COLOR}, "colour"},
        std::tuple{Decode::kGrey8, int{cv::IMREAD_GRAYSCALE}, "grey"},
        std::tuple{Decode::kGreyAnyDepth, cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH,
                   "grey, any depth"}}) {
    const cv::Mat expected = cv::imread(file.string(), flags);
    ASSERT_FALSE(expected.empty()) << file << " " << name;
    const cv::Mat ours = ReadFile(file, decode);
    ASSERT_EQ(ours.type(), expected.type()) << file << " " << name;
    ASSERT_EQ(ours.size(), expected.size()) << file << " " << name;
    EXPECT_EQ(cv::norm(ours, expected, cv::NORM_INF), 0.0) << file << " " << name;
  }
}

TEST_F(ImageIoTest, PngsWrittenByOpenCvDecodeAsImreadDecodesThem) {
  for (const int depth : {CV_8U, CV_16U}) {
    for (const int channels : {1, 3, 4}) {
      const fs::path file =
          dir_ / ("cv_" + std::to_string(depth) + "_" + std::to_string(channels) + ".png");
      ASSERT_TRUE(cv::imwrite(file.string(), Pattern(depth, channels)));
      ExpectSameAsImread(file);
    }
  }
}

TEST_F(ImageIoTest, EveryOtherPngTypeDecodesAsImreadDecodesIt) {
  const int w = 29, h = 17;
  for (const int bits : {1, 2, 4}) {  // low-bit grey
    const fs::path file = dir_ / ("grey" + std::to_string(bits) + ".png");
    WriteRawPng(file, w, h, bits, PNG_COLOR_TYPE_GRAY, PackedRows(w, h, bits, 1 << bits), false);
    ExpectSameAsImread(file);
  }
  std::vector<png_color> palette;
  for (int i = 0; i < 16; ++i) {
    palette.push_back({static_cast<png_byte>(i * 16), static_cast<png_byte>(255 - i * 9),
                       static_cast<png_byte>((i * 77) % 256)});
  }
  for (const int bits : {2, 4, 8}) {  // palettes, some entries transparent
    const fs::path file = dir_ / ("palette" + std::to_string(bits) + ".png");
    const int levels = std::min(1 << bits, 16);
    WriteRawPng(file, w, h, bits, PNG_COLOR_TYPE_PALETTE, PackedRows(w, h, bits, levels), false,
                std::vector<png_color>(palette.begin(), palette.begin() + levels), {0, 128});
    ExpectSameAsImread(file);
  }
  // Interlaced RGB and grey + alpha (16 bits), from the 8- and 16-bit patterns.
  const cv::Mat rgb = Pattern(CV_8U, 3, w, h);
  std::vector<std::vector<std::uint8_t>> rgb_rows;
  for (int y = 0; y < h; ++y)
    rgb_rows.emplace_back(rgb.ptr<std::uint8_t>(y), rgb.ptr<std::uint8_t>(y) + 3 * w);
  WriteRawPng(dir_ / "interlaced.png", w, h, 8, PNG_COLOR_TYPE_RGB, rgb_rows, true);
  ExpectSameAsImread(dir_ / "interlaced.png");
  const cv::Mat ga = Pattern(CV_16U, 2, w, h);
  std::vector<std::vector<std::uint8_t>> ga_rows;
  for (int y = 0; y < h; ++y) {
    std::vector<std::uint8_t> row;
    for (int i = 0; i < 2 * w; ++i) {  // PNG samples are big-endian
      const std::uint16_t v = ga.ptr<std::uint16_t>(y)[i];
      row.push_back(static_cast<std::uint8_t>(v >> 8));
      row.push_back(static_cast<std::uint8_t>(v));
    }
    ga_rows.push_back(std::move(row));
  }
  WriteRawPng(dir_ / "grey_alpha16.png", w, h, 16, PNG_COLOR_TYPE_GRAY_ALPHA, ga_rows, false);
  ExpectSameAsImread(dir_ / "grey_alpha16.png");
}

TEST_F(ImageIoTest, OtherFormatsGoThroughTheImgcodecsModule) {
  ASSERT_TRUE(fs::exists(ImgcodecsModulePath())) << ImgcodecsModulePath();
  for (const char* ext : {".jpg", ".bmp", ".ppm", ".tiff"}) {
    const fs::path file = dir_ / (std::string("pattern") + ext);
    ASSERT_TRUE(cv::imwrite(file.string(), Pattern(CV_8U, 3))) << ext;
    ExpectSameAsImread(file);
  }
}

TEST_F(ImageIoTest, UndecodableFilesGiveAnEmptyMatrixLikeImread) {
  const fs::path good = dir_ / "good.png";
  ASSERT_TRUE(cv::imwrite(good.string(), Pattern(CV_8U, 3)));
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const std::size_t keep : {std::size_t{8}, std::size_t{40}, bytes.size() / 2}) {
    const fs::path cut = dir_ / ("cut" + std::to_string(keep) + ".png");
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
    EXPECT_TRUE(cv::imread(cut.string()).empty()) << keep;
    EXPECT_TRUE(ReadFile(cut, Decode::kBgr8).empty()) << keep;
  }
  EXPECT_TRUE(ReadFile(dir_ / "missing.png", Decode::kBgr8).empty());
}

TEST_F(ImageIoTest, EncodedPngsDecodeToTheMatrixEncoded) {
  for (const int depth : {CV_8U, CV_16U}) {
    for (const int channels : {1, 3, 4}) {
      const cv::Mat m = Pattern(depth, channels);
      const std::vector<std::uint8_t> png = EncodePng(m);
      const cv::Mat back = cv::imdecode(png, cv::IMREAD_UNCHANGED);
      ASSERT_EQ(back.type(), m.type()) << depth << " " << channels;
      EXPECT_EQ(cv::norm(back, m, cv::NORM_INF), 0.0) << depth << " " << channels;
    }
  }
  EXPECT_THROW((void)EncodePng(cv::Mat(4, 4, CV_32FC1)), std::invalid_argument);
  EXPECT_THROW((void)EncodePng(cv::Mat(4, 4, CV_8UC2)), std::invalid_argument);
  EXPECT_THROW((void)EncodePng(cv::Mat()), std::invalid_argument);
}

}  // namespace
}  // namespace beeloop::image_io
