#pragma once
/// Photographic test textures (flow/test/data/textures, CC0, README there) and
/// frame pairs moved by exact subpixel shifts and small rotations.
///
/// A shift is a phase ramp on the discrete Fourier transform: the exact shift
/// of the trigonometric interpolant of the pixels, which is what a band-limited
/// scene sampled by the sensor would give. The crop is mirrored to twice its
/// side first, so its periodic continuation has no step at the edges (a step
/// would ring into the picture), and the frames are cut from well inside the
/// crop. A rotation is three Fourier shears (x, y, x; Unser et al. 1995), each
/// an exact 1-D shift per row or column, so it is exact up to the periodic
/// wrap of the shears far outside the window. Both frames are rounded to 8 bits
/// like the sensor's; the previous frame is the unmoved crop itself.

#include <cmath>
#include <complex>
#include <cstdint>
#include <fstream>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "beeloop/core/image.hpp"

namespace beeloop::flow::testing {

/// Folder of the shipped textures (set by flow/CMakeLists.txt).
inline std::string TextureDirectory() { return BEELOOP_FLOW_TEXTURE_DIR; }

/// Reads a binary 8-bit PGM (P5, maxval 255).
/// @throws std::runtime_error naming the file if it is missing or not such a PGM.
inline Image ReadPgm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("ReadPgm: cannot open '" + path + "'");
  std::string magic;
  int width = 0;
  int height = 0;
  int maxval = 0;
  in >> magic >> width >> height >> maxval;
  if (magic != "P5" || width <= 0 || height <= 0 || maxval != 255) {
    throw std::runtime_error("ReadPgm: expected an 8-bit binary PGM (P5, maxval 255) in '" + path +
                             "', found magic '" + magic + "' maxval " + std::to_string(maxval));
  }
  in.get();  // the single whitespace byte before the pixels
  Image image(width, height, 1);
  in.read(reinterpret_cast<char*>(image.data()), static_cast<std::streamsize>(image.size_bytes()));
  if (!in) throw std::runtime_error("ReadPgm: '" + path + "' is shorter than its header says");
  return image;
}

/// A square patch of a texture, ready to render moved copies of its centre.
class FourierPatch {
 public:
  /// The patch is the side x side square of `texture` at (x0, y0).
  FourierPatch(const Image& texture, int x0, int y0, int side) : side_(side) {
    if (x0 < 0 || y0 < 0 || x0 + side > texture.width() || y0 + side > texture.height()) {
      throw std::invalid_argument("FourierPatch: patch outside the texture");
    }
    const int n = 2 * side;
    padded_ = cv::Mat(n, n, CV_64FC2, cv::Scalar(0, 0));
    for (int y = 0; y < n; ++y) {
      const int sy = y < side ? y : n - 1 - y;  // mirror: continuous periodic extension
      for (int x = 0; x < n; ++x) {
        const int sx = x < side ? x : n - 1 - x;
        padded_.at<cv::Vec2d>(y, x) = {static_cast<double>(texture.at(x0 + sx, y0 + sy)), 0.0};
      }
    }
    cv::dft(padded_, spectrum_);
  }

  /// The size x size frame at the patch centre whose content is the patch moved
  /// by (dx, dy) px and turned by `rotation_rad` about the frame centre
  /// (positive turns +u towards +v, as SyntheticTexture::Render). The true flow
  /// of frame pixel p is then shift + (R(rotation) - I)(p - c), whose mean over
  /// the frame is the shift.
  [[nodiscard]] Image Render(int size, double dx_px, double dy_px, double rotation_rad) const {
    const int n = 2 * side_;
    const int x0 = (side_ - size) / 2;
    const double centre = x0 + 0.5 * (size - 1);
    cv::Mat moved;
    if (rotation_rad == 0.0) {
      moved = spectrum_.clone();
      PhaseRamp2d(moved, dx_px, dy_px);
      cv::idft(moved, moved, cv::DFT_SCALE);
    } else {
      // R = Sx(a) Sy(b) Sx(a), a = -tan(theta / 2), b = sin(theta); each shear
      // moves row (column) y (x) by a (y - c) (b (x - c)).
      const double a = -std::tan(0.5 * rotation_rad);
      const double b = std::sin(rotation_rad);
      moved = padded_.clone();
      ShearRows(moved, a, centre);
      cv::Mat t = moved.t();
      ShearRows(t, b, centre);
      moved = t.t();
      ShearRows(moved, a, centre);
      cv::dft(moved, moved);
      PhaseRamp2d(moved, dx_px, dy_px);
      cv::idft(moved, moved, cv::DFT_SCALE);
    }
    Image out(size, size, 1);
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        const double v = moved.at<cv::Vec2d>(x0 + y, x0 + x)[0];
        out.at(x, y) = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 255.0)));
      }
    }
    (void)n;
    return out;
  }

 private:
  static double SignedFrequency(int k, int n) { return k <= n / 2 ? k : k - n; }

  // Multiplies the spectrum by exp(-2 pi i (kx dx + ky dy) / n): content moves by +(dx, dy).
  static void PhaseRamp2d(cv::Mat& spectrum, double dx_px, double dy_px) {
    const int n = spectrum.rows;
    constexpr double kTwoPi = 6.283185307179586;
    std::vector<std::complex<double>> ramp_x(static_cast<std::size_t>(n));
    std::vector<std::complex<double>> ramp_y(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      ramp_x[static_cast<std::size_t>(k)] =
          std::polar(1.0, -kTwoPi * SignedFrequency(k, n) * dx_px / n);
      ramp_y[static_cast<std::size_t>(k)] =
          std::polar(1.0, -kTwoPi * SignedFrequency(k, n) * dy_px / n);
    }
    for (int ky = 0; ky < n; ++ky) {
      auto* row = spectrum.ptr<std::complex<double>>(ky);
      const std::complex<double> ry = ramp_y[static_cast<std::size_t>(ky)];
      for (int kx = 0; kx < n; ++kx) row[kx] *= ry * ramp_x[static_cast<std::size_t>(kx)];
    }
  }

  // Moves row y of the complex image by slope (y - centre) px along x, each an exact 1-D shift.
  static void ShearRows(cv::Mat& image, double slope, double centre) {
    const int n = image.cols;
    constexpr double kTwoPi = 6.283185307179586;
    cv::dft(image, image, cv::DFT_ROWS);
    for (int y = 0; y < image.rows; ++y) {
      const double shift = slope * (y - centre);
      for (int kx = 0; kx < n; ++kx) {
        auto& z = image.at<cv::Vec2d>(y, kx);
        const std::complex<double> c =
            std::complex<double>(z[0], z[1]) *
            std::polar(1.0, -kTwoPi * SignedFrequency(kx, n) * shift / n);
        z = {c.real(), c.imag()};
      }
    }
    cv::idft(image, image, cv::DFT_ROWS | cv::DFT_SCALE);
    // Keep the image real: the imaginary part is only the Nyquist bin's rounding.
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < n; ++x) image.at<cv::Vec2d>(y, x)[1] = 0.0;
    }
  }

  int side_;
  cv::Mat padded_;
  cv::Mat spectrum_;
};

}  // namespace beeloop::flow::testing
