#pragma once
/// Image types that flow between the sensor, the flow estimator and tools.
///
/// Pixel (0, 0) is the top-left corner of the image; columns grow to the
/// right (image x, "u") and rows grow downwards (image y, "v"). See
/// docs/frames.md for how image axes relate to the body frame.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace beeloop {

/// A non-owning view of an 8-bit single-channel image (row-major).
struct ImageView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  /// Bytes between the starts of two consecutive rows (>= width).
  std::ptrdiff_t stride_bytes = 0;

  [[nodiscard]] bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  [[nodiscard]] std::uint8_t at(int x, int y) const { return data[y * stride_bytes + x]; }
  [[nodiscard]] const std::uint8_t* row(int y) const { return data + y * stride_bytes; }
};

/// A non-owning view of a single-channel float image (row-major): a sensor's
/// pixel response before its ADC, in ADC codes (SensorFrame::response), for
/// flow that can read what the 8-bit image rounds away.
struct ResponseView {
  const float* data = nullptr;
  int width = 0;
  int height = 0;
  /// Floats (not bytes) between the starts of two consecutive rows (>= width).
  std::ptrdiff_t stride = 0;

  [[nodiscard]] bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  [[nodiscard]] float at(int x, int y) const { return data[y * stride + x]; }
  [[nodiscard]] const float* row(int y) const { return data + y * stride; }
};

/// An owning 8-bit image with 1 (intensity) or 3 (RGB, interleaved) channels.
class Image {
 public:
  Image() = default;
  Image(int width, int height, int channels) : width_(width), height_(height), channels_(channels) {
    if (width < 0 || height < 0 || (channels != 1 && channels != 3)) {
      throw std::invalid_argument("Image: expected width, height >= 0 and 1 or 3 channels, got " +
                                  std::to_string(width) + "x" + std::to_string(height) + "x" +
                                  std::to_string(channels));
    }
    pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) *
                       static_cast<std::size_t>(channels),
                   0);
  }

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] int channels() const { return channels_; }
  [[nodiscard]] bool empty() const { return pixels_.empty(); }
  [[nodiscard]] std::uint8_t* data() { return pixels_.data(); }
  [[nodiscard]] const std::uint8_t* data() const { return pixels_.data(); }
  [[nodiscard]] std::size_t size_bytes() const { return pixels_.size(); }
  [[nodiscard]] std::uint8_t& at(int x, int y, int c = 0) {
    return pixels_[(static_cast<std::size_t>(y) * width_ + x) * channels_ + c];
  }
  [[nodiscard]] std::uint8_t at(int x, int y, int c = 0) const {
    return pixels_[(static_cast<std::size_t>(y) * width_ + x) * channels_ + c];
  }

  /// View of a single-channel image; throws if the image has 3 channels.
  [[nodiscard]] ImageView view() const {
    if (channels_ != 1) throw std::logic_error("Image::view: image is not single-channel");
    return ImageView{pixels_.data(), width_, height_, static_cast<std::ptrdiff_t>(width_)};
  }

 private:
  int width_ = 0;
  int height_ = 0;
  int channels_ = 1;
  std::vector<std::uint8_t> pixels_;
};

}  // namespace beeloop
