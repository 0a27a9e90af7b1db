#pragma once
/// The Centeye FireflySmall's pixel array and binning network (paper Section
/// II-B-1), in one place for the sensor model (sensors/) and the bridge
/// board's firmware (hardware/firmware/), so a virtual and a real chip cannot
/// disagree about what the array is.
///
/// Freestanding on purpose: no includes, nothing but constexpr, because the
/// firmware that includes it is cross-compiled for the board without a
/// hosted library.

namespace beeloop::firefly {

/// Rows and columns of the physical array (2.4 mm x 4.7 mm at 18.3 um).
inline constexpr int kRows = 128;
inline constexpr int kColumns = 256;
/// Pixel pitch, micrometres.
inline constexpr double kPixelPitch_um = 18.3;

/// The binning switches (HSW, VSW) repeat every 8 pixels, so a superpixel is
/// 1, 2, 4 or 8 pixels a side.
inline constexpr int kSwitchGroup = 8;
inline constexpr int kMinBinning = 1;
inline constexpr int kMaxBinning = kSwitchGroup;

/// True for the superpixel sides the binning network can make.
[[nodiscard]] constexpr bool IsBinningFactor(int factor) {
  return factor == 1 || factor == 2 || factor == 4 || factor == 8;
}

static_assert(IsBinningFactor(kMinBinning) && IsBinningFactor(kMaxBinning));
static_assert(kRows % kSwitchGroup == 0 && kColumns % kSwitchGroup == 0,
              "the switch groups tile the array");

}  // namespace beeloop::firefly
