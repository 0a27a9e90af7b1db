#pragma once
/// Reading and writing image files without loading OpenCV's imgcodecs at
/// start-up. libopencv_imgcodecs pulls in about 130 shared libraries (GDAL,
/// DICOM, HDF5, poppler, ...): loading and relocating them took about 110 ms
/// of every beeloop process, more than a fifth of a hover run's start-up
/// (docs/performance.md). So PNG, the format beeloop writes and the default
/// scene ships, is read and written here with libpng directly; any other
/// format is handed to imgcodecs through a small module
/// (lib/beeloop/libbeeloop_imgcodecs.so) loaded the first time one is read.
/// Decoded pixels are those cv::imread gives for the same flags (tested
/// against it in core/test/image_io_test.cpp).

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace beeloop::image_io {

/// What to decode a file into; each is one of cv::imread's flag sets.
enum class Decode {
  kBgr8,         ///< cv::IMREAD_COLOR: 8-bit, 3 channels, BGR
  kGrey8,        ///< cv::IMREAD_GRAYSCALE: 8-bit, 1 channel
  kGreyAnyDepth  ///< cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH: 1 channel, 8 or 16 bits
};

/// The image in `file`, or an empty matrix when it cannot be decoded (as
/// cv::imread). Throws std::runtime_error only when a non-PNG file needs the
/// imgcodecs module and it cannot be loaded (the message says where it was
/// looked for).
[[nodiscard]] cv::Mat ReadFile(const std::filesystem::path& file, Decode decode);

/// PNG encoding of an 8- or 16-bit matrix of 1 (grey), 3 (BGR) or 4 (BGRA)
/// channels, as cv::imencode(".png") stores it; throws std::invalid_argument
/// for any other type and std::runtime_error if libpng fails.
[[nodiscard]] std::vector<std::uint8_t> EncodePng(const cv::Mat& image);

/// Where the imgcodecs module is looked for: lib/beeloop next to libbeeloop_core.
[[nodiscard]] std::filesystem::path ImgcodecsModulePath();

}  // namespace beeloop::image_io
