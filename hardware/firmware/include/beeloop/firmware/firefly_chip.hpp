#pragma once
/// The FireflySmall chip layer: bring-up, probe, binning mode and read-out,
/// written against the abstract ChipBus. The same source runs on the
/// microcontroller (firmware core), on a Linux host driving GPIO lines
/// directly, and in the tests against the chip emulator.
///
/// Portable and freestanding: no exceptions, no heap; errors are ChipStatus.

#include <cstddef>
#include <cstdint>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/firmware/firefly_registers.hpp"

namespace beeloop::firmware {

enum class ChipStatus : std::uint8_t {
  kOk = 0,
  kNotInitialised = 1,  ///< Init() has not run
  kNoChip = 2,          ///< the probe saw no chip answering
  kBadMode = 3,         ///< binning factor or region out of range
  kBadRegister = 4,     ///< a value that does not fit its register
  kBufferTooSmall = 5,
  kFloatingBus = 6,  ///< the probe's two reads with nothing changed differed
};

[[nodiscard]] const char* ToString(ChipStatus status);

/// A read-out mode: superpixels of bin_rows (M) x bin_cols (N) physical pixels
/// over the physical region [first_row, first_row + rows) x [first_col, first_col + cols).
struct ChipMode {
  std::uint8_t bin_rows = 1;
  std::uint8_t bin_cols = 1;
  std::uint16_t first_row = 0;
  std::uint16_t first_col = 0;
  std::uint16_t rows = kRows;
  std::uint16_t cols = kColumns;

  [[nodiscard]] std::uint16_t output_rows() const { return rows / bin_rows; }
  [[nodiscard]] std::uint16_t output_cols() const { return cols / bin_cols; }
  [[nodiscard]] std::size_t output_pixels() const {
    return static_cast<std::size_t>(output_rows()) * output_cols();
  }
};

/// Checks a mode: M and N in {1, 2, 4, 8}; the region inside the array and
/// made of whole superpixels (its start and size divisible by the binning,
/// because the switch groups start at pixel 0 and repeat every 8).
[[nodiscard]] ChipStatus ValidateMode(const ChipMode& mode);

/// A centred square region of side_px physical pixels (side_px <= 128, a
/// multiple of 16 so that the start falls on a switch group boundary).
[[nodiscard]] ChipMode CentredSquareMode(int side_px, int bin_rows, int bin_cols);

/// What the probe saw: the ADC codes of kProbePixels pixels of the centre row,
/// read twice with nothing changed, then once more after stepping the bottom
/// of the ADC range (RESB 63 -> 31). A chip repeats its codes (to its
/// temporal noise) and moves them with the reference; an empty bus with
/// pull-ups reads one value every time; a floating bus reads noise, which
/// changes with the step but fails to repeat without it.
struct ProbeResult {
  static constexpr int kProbePixels = 16;
  /// Mean |change| a chip must show, ADC codes: the range step moves every code
  /// above the new bottom by about a quarter of full scale.
  static constexpr int kMinMeanChangeCodes = 8;
  /// Mean |change| allowed between the two reads with nothing changed: a
  /// chip's temporal noise of sigma codes gives about 1.13 sigma (so up to
  /// sigma = 7 codes passes); a floating bus about 85.
  static constexpr int kMaxMeanRepeatCodes = 8;
  std::uint8_t before[kProbePixels] = {};
  std::uint8_t repeat[kProbePixels] = {};
  std::uint8_t after[kProbePixels] = {};
  int sum_abs_change_codes = 0;  ///< before -> after, over the pixels
  int sum_abs_repeat_codes = 0;  ///< before -> repeat, over the pixels
  bool all_reads_equal = false;  ///< a pulled bus reads one value
  [[nodiscard]] bool repeats() const {
    return sum_abs_repeat_codes <= kMaxMeanRepeatCodes * kProbePixels;
  }
  [[nodiscard]] bool chip_answered() const {
    return repeats() && sum_abs_change_codes >= kMinMeanChangeCodes * kProbePixels &&
           !all_reads_equal;
  }
};

class FireflyChip {
 public:
  explicit FireflyChip(ChipBus& bus) : bus_(bus) {}

  /// Bring-up in Centeye's order: linear regulators; RESB, REST and YUKNBIAS
  /// (which must precede the bias generators); open the vault; NBIAS,
  /// PRSUPPLY, ANALOGOUTBIAS, VREF; CONNECTVDDA on; close the vault; row
  /// amplifier to straight output, ADC on, focal plane to read rows; binning off.
  void Init();

  /// Known-response check: steps the ADC range and expects the codes to move.
  /// Needs Init(). kNoChip when nothing answered; `result` says what was read.
  ChipStatus Probe(ProbeResult* result);

  /// Sets the binning switches (VSW / HSW) and the region read by ReadFrame.
  ChipStatus SetMode(const ChipMode& mode);
  [[nodiscard]] const ChipMode& mode() const { return mode_; }

  /// Reads every superpixel of the mode: per superpixel row ROWSEL, the AMPOP
  /// sequence 42 -> 41 -> 21 about 1 us apart, then COLSEL and one conversion
  /// per superpixel. The lens inverts the image, so pixels are stored in
  /// reverse order (as Centeye's firmware does) and `out` is upright:
  /// row-major, mode().output_rows() x mode().output_cols() bytes.
  ChipStatus ReadFrame(std::uint8_t* out, std::size_t capacity);
  /// One superpixel row of ReadFrame: row `index` (0 = the mode's first) into
  /// the place ReadFrame puts it, so that reading every index in turn gives
  /// ReadFrame's bytes. kBadMode for an index past the mode's rows.
  ChipStatus ReadRow(std::uint16_t index, std::uint8_t* out, std::size_t capacity);

  /// One register write (two bus bytes). kBadRegister if the value does not fit.
  ChipStatus WriteRegister(std::uint8_t addr, std::uint8_t value);
  /// A vaulted bias: open the vault, write, close it (Firefly::SendCommand).
  ChipStatus WriteVaultedRegister(std::uint8_t addr, std::uint8_t value);

  [[nodiscard]] bool initialised() const { return initialised_; }

 private:
  void OpenVault();
  void CloseVault();
  void SelectRowAndAmplify(std::uint16_t row);

  ChipBus& bus_;
  ChipMode mode_{};
  bool initialised_ = false;
};

}  // namespace beeloop::firmware
