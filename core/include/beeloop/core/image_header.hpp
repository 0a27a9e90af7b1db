#pragma once
/// Before an image file is decoded: how big does it say it is? A decoder
/// allocates what the header claims before it reads a pixel, so a small file
/// (a PNG of 20000 x 20000 in 389 KB) can demand gigabytes. This reads only the
/// header of the formats beeloop accepts (PNG, JPEG, BMP, PNM/PAM/PFM, TIFF,
/// WebP) and refuses an image over a pixel cap before any decoder sees it.
/// No image library is needed: core knows no OpenCV.
///
/// Use, wherever a user-named image file is decoded:
///
///     const beeloop::ImageHeader h = beeloop::CheckImageFile(path);  // throws ImageError
///     cv::Mat m = beeloop::image_io::ReadFile(path, ...);  // core/image_io
///     beeloop::CheckDecodedSize(h, m.cols, m.rows, path);             // throws ImageError

#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>

#include "beeloop/core/errors.hpp"

namespace beeloop {

/// The most pixels (width x height) an image file may declare: 64 Mi pixels,
/// e.g. 8192 x 8192. Far above any texture, height map, sky face or camera frame
/// beeloop uses, and at 16-bit RGBA still only 512 MiB decoded.
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t{1} << 26;

/// Bytes of a JPEG or TIFF file searched for the size (JPEG APPn segments such as
/// EXIF thumbnails and ICC profiles may come first): 16 MiB.
inline constexpr std::uint64_t kMaxImageHeaderSearchBytes = std::uint64_t{16} << 20;

/// An image file that cannot be read, is not in a known format, or declares a
/// size that is refused. A ConfigError: an image a user names is input, and the
/// command-line tools report input errors with exit code 2. what() starts with
/// "image '<file>': ".
class BEELOOP_EXPORT ImageError : public ConfigError {
 public:
  using ConfigError::ConfigError;
};

/// What an image file's header declares.
struct ImageHeader {
  std::string format;  ///< "PNG", "JPEG", "BMP", "PNM", "PAM", "PFM", "TIFF", "WebP"
  std::uint64_t width = 0;
  std::uint64_t height = 0;
  [[nodiscard]] std::uint64_t Pixels() const { return width * height; }
};

/// Parses the header at the start of `in` (positioned at the file's first byte).
/// Throws ImageError (message without the file name) for an unknown format, a
/// truncated or malformed header, or a zero width or height.
[[nodiscard]] ImageHeader ParseImageHeader(std::istream& in);

/// Checks `file` before it is decoded: a regular file (not a FIFO, directory or
/// device), a header ParseImageHeader reads, and at most `max_pixels` pixels.
/// Returns the header; throws ImageError naming the file, what was expected and
/// what was found.
ImageHeader CheckImageFile(const std::filesystem::path& file,
                           std::uint64_t max_pixels = kMaxImagePixels);

/// After decoding: the decoder's size must be the header's (a JPEG's EXIF
/// orientation may swap the two). Throws ImageError naming the file otherwise.
void CheckDecodedSize(const ImageHeader& header, std::int64_t decoded_width,
                      std::int64_t decoded_height, const std::filesystem::path& file);

}  // namespace beeloop
