#include "image_io.hpp"

#include <dlfcn.h>
#include <png.h>
#include <zlib.h>

#include <bit>
#include <csetjmp>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <opencv2/imgcodecs.hpp>  // the IMREAD_ flags only: nothing of it is linked
#include <stdexcept>

#include "beeloop/core/plugin_loader.hpp"

namespace beeloop::image_io {
namespace {

constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

// libpng reports an error by calling this, which must not return: back to the
// setjmp in DecodePng / EncodePng, which give up (an empty matrix, or a throw
// after libpng's state is freed). Warnings (a bad CRC in an ancillary chunk,
// ...) are not errors to cv::imread either.
[[noreturn]] void OnPngError(png_structp png, png_const_charp) { png_longjmp(png, 1); }
void OnPngWarning(png_structp, png_const_charp) {}

struct MemoryReader {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t offset;
};

void ReadFromMemory(png_structp png, png_bytep out, png_size_t n) {
  auto* r = static_cast<MemoryReader*>(png_get_io_ptr(png));
  if (n > r->size - r->offset) png_error(png, "truncated");
  std::memcpy(out, r->data + r->offset, n);
  r->offset += n;
}

void WriteToVector(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), data, data + n);
}
void Flush(png_structp) {}

/// The libpng transformations that give cv::imread's pixels for `decode`: 16
/// bits kept only for kGreyAnyDepth, alpha dropped, palettes and low bit
/// depths expanded, colour as BGR, or grey with the coefficients 0.299 and
/// 0.587 for red and green (libpng's fixed-point RGB to grey).
cv::Mat DecodePng(const std::vector<std::uint8_t>& bytes, Decode decode) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, &OnPngError, &OnPngWarning);
  if (png == nullptr) return {};
  png_infop info = png_create_info_struct(png);
  MemoryReader reader{bytes.data(), bytes.size(), 0};
  // Everything with a destructor exists before setjmp, so that a longjmp back
  // to it skips none (the rule that makes setjmp defined in C++).
  cv::Mat out;
  std::vector<png_bytep> rows;
  if (info == nullptr || setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_read_struct(&png, info != nullptr ? &info : nullptr, nullptr);
    return {};
  }
  png_set_read_fn(png, &reader, &ReadFromMemory);
  png_read_info(png, info);
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, colour_type = 0;
  png_get_IHDR(png, info, &width, &height, &bit_depth, &colour_type, nullptr, nullptr, nullptr);
  const bool colour = decode == Decode::kBgr8;
  const bool keep_16 = decode == Decode::kGreyAnyDepth && bit_depth == 16;
  if (bit_depth == 16) {
    if (!keep_16) {
      png_set_strip_16(png);
    } else if constexpr (std::endian::native == std::endian::little) {
      png_set_swap(png);  // PNG stores 16-bit samples big-endian
    }
  }
  png_set_strip_alpha(png);
  if (colour_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((colour_type & PNG_COLOR_MASK_COLOR) == 0 && bit_depth < 8) {
    png_set_expand_gray_1_2_4_to_8(png);
  }
  if ((colour_type & PNG_COLOR_MASK_COLOR) != 0 && colour) {
    png_set_bgr(png);
  } else if (colour) {
    png_set_gray_to_rgb(png);
  } else {
    png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  out.create(static_cast<int>(height), static_cast<int>(width),
             CV_MAKETYPE(keep_16 ? CV_16U : CV_8U, colour ? 3 : 1));
  rows.resize(height);
  for (png_uint_32 y = 0; y < height; ++y) rows[y] = out.ptr<std::uint8_t>(static_cast<int>(y));
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return out;
}

using ReadFunction = bool (*)(const char*, int, cv::Mat*);

/// The module's reader, loaded on first use (thread-safe).
ReadFunction ImgcodecsReader() {
  static std::once_flag once;
  static ReadFunction read = nullptr;
  static std::string error;
  std::call_once(once, [] {
    const std::filesystem::path module = ImgcodecsModulePath();
    void* handle = ::dlopen(module.c_str(), RTLD_NOW | RTLD_LOCAL);
    // Built with append: GCC 12 warns falsely (-Wrestrict) on "'" + string + ....
    error.append("the image decoder module '").append(module.string()).append("' ");
    if (handle == nullptr) {
      const char* why = ::dlerror();
      error.append("cannot be loaded: ").append(why != nullptr ? why : "unknown error");
      return;
    }
    read = reinterpret_cast<ReadFunction>(::dlsym(handle, "beeloop_imgcodecs_read"));
    error.append("has no beeloop_imgcodecs_read");
  });
  if (read == nullptr) throw std::runtime_error(error);
  return read;
}

int ImreadFlags(Decode decode) {
  switch (decode) {
    case Decode::kBgr8:
      return cv::IMREAD_COLOR;
    case Decode::kGrey8:
      return cv::IMREAD_GRAYSCALE;
    case Decode::kGreyAnyDepth:
      return cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH;
  }
  return cv::IMREAD_COLOR;
}

}  // namespace

std::filesystem::path ImgcodecsModulePath() {
  return BundledPluginDirectory().parent_path() / "libbeeloop_imgcodecs.so";
}

cv::Mat ReadFile(const std::filesystem::path& file, Decode decode) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return {};
  // The signature decides; only a PNG is read here, whole. Any other file is
  // left to the module, which reads it itself.
  char signature[sizeof kPngSignature] = {};
  if (in.read(signature, sizeof signature) &&
      std::memcmp(signature, kPngSignature, sizeof kPngSignature) == 0) {
    std::vector<std::uint8_t> bytes(signature, signature + sizeof signature);
    bytes.insert(bytes.end(), std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    return DecodePng(bytes, decode);
  }
  cv::Mat out;
  if (!ImgcodecsReader()(file.c_str(), ImreadFlags(decode), &out)) return {};
  return out;
}

std::vector<std::uint8_t> EncodePng(const cv::Mat& image) {
  const int depth = image.depth(), channels = image.channels();
  if ((depth != CV_8U && depth != CV_16U) || (channels != 1 && channels != 3 && channels != 4) ||
      image.empty()) {
    throw std::invalid_argument(
        "EncodePng: expected a non-empty 8- or 16-bit image of 1, 3 or 4 channels, found depth " +
        std::to_string(depth) + " with " + std::to_string(channels) + " channels");
  }
  std::vector<std::uint8_t> out;
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, &OnPngError, &OnPngWarning);
  if (png == nullptr) throw std::runtime_error("EncodePng: libpng could not start");
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.rows));
  for (int y = 0; y < image.rows; ++y)
    rows[static_cast<std::size_t>(y)] = const_cast<png_bytep>(image.ptr<std::uint8_t>(y));
  if (info == nullptr || setjmp(png_jmpbuf(png)) != 0) {
    png_destroy_write_struct(&png, info != nullptr ? &info : nullptr);
    throw std::runtime_error("EncodePng: libpng failed");
  }
  png_set_write_fn(png, &out, &WriteToVector, &Flush);
  const int colour_type = channels == 1   ? PNG_COLOR_TYPE_GRAY
                          : channels == 3 ? PNG_COLOR_TYPE_RGB
                                          : PNG_COLOR_TYPE_RGB_ALPHA;
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.cols),
               static_cast<png_uint_32>(image.rows), depth == CV_16U ? 16 : 8, colour_type,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // Fast: these are run outputs and snapshots, written while a user waits.
  png_set_compression_level(png, Z_BEST_SPEED);
  png_write_info(png, info);
  if (channels >= 3) png_set_bgr(png);
  if constexpr (std::endian::native == std::endian::little) {
    if (depth == CV_16U) png_set_swap(png);
  }
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace beeloop::image_io
