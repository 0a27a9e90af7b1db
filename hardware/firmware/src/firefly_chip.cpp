#include "beeloop/firmware/firefly_chip.hpp"

namespace beeloop::firmware {

const char* ToString(ChipStatus status) {
  switch (status) {
    case ChipStatus::kOk:
      return "ok";
    case ChipStatus::kNotInitialised:
      return "chip not initialised";
    case ChipStatus::kNoChip:
      return "no chip answering";
    case ChipStatus::kBadMode:
      return "bad mode";
    case ChipStatus::kBadRegister:
      return "value does not fit the register";
    case ChipStatus::kBufferTooSmall:
      return "buffer too small";
    case ChipStatus::kFloatingBus:
      return "the data bus floats (repeated reads differ)";
  }
  return "unknown";
}

ChipStatus ValidateMode(const ChipMode& m) {
  if (!IsBinningFactor(m.bin_rows) || !IsBinningFactor(m.bin_cols)) return ChipStatus::kBadMode;
  if (m.rows == 0 || m.cols == 0) return ChipStatus::kBadMode;
  if (m.first_row + m.rows > kRows || m.first_col + m.cols > kColumns) return ChipStatus::kBadMode;
  if (m.first_row % m.bin_rows != 0 || m.rows % m.bin_rows != 0) return ChipStatus::kBadMode;
  if (m.first_col % m.bin_cols != 0 || m.cols % m.bin_cols != 0) return ChipStatus::kBadMode;
  return ChipStatus::kOk;
}

ChipMode CentredSquareMode(int side_px, int bin_rows, int bin_cols) {
  ChipMode m;
  m.bin_rows = static_cast<std::uint8_t>(bin_rows);
  m.bin_cols = static_cast<std::uint8_t>(bin_cols);
  m.rows = static_cast<std::uint16_t>(side_px);
  m.cols = static_cast<std::uint16_t>(side_px);
  m.first_row = static_cast<std::uint16_t>((kRows - side_px) / 2);
  m.first_col = static_cast<std::uint16_t>((kColumns - side_px) / 2);
  return m;
}

ChipStatus FireflyChip::WriteRegister(std::uint8_t addr, std::uint8_t value) {
  BusWrite w;
  if (!EncodeWrite(addr, value, &w)) return ChipStatus::kBadRegister;
  bus_.WriteByte(w.address_byte);
  bus_.WriteByte(w.data_byte);
  return ChipStatus::kOk;
}

void FireflyChip::OpenVault() {
  (void)WriteRegister(reg::kBiasSwitch1, kVaultKeys[0]);
  (void)WriteRegister(reg::kBiasSwitch2, kVaultKeys[1]);
  (void)WriteRegister(reg::kBiasSwitch3, kVaultKeys[2]);
}

void FireflyChip::CloseVault() {
  // Any value other than the key closes the vault.
  (void)WriteRegister(reg::kBiasSwitch1, 0);
  (void)WriteRegister(reg::kBiasSwitch2, 0);
  (void)WriteRegister(reg::kBiasSwitch3, 0);
}

ChipStatus FireflyChip::WriteVaultedRegister(std::uint8_t addr, std::uint8_t value) {
  BusWrite unused;
  if (!EncodeWrite(addr, value, &unused)) return ChipStatus::kBadRegister;
  OpenVault();
  const ChipStatus status = WriteRegister(addr, value);
  CloseVault();
  return status;
}

void FireflyChip::Init() {
  // Every value below fits its register, so the statuses are ignored.
  (void)WriteRegister(reg::kLinReg1, 0x24);
  (void)WriteRegister(reg::kLinReg2, 0x04);
  (void)WriteRegister(reg::kLinReg3, 0x05);
  (void)WriteRegister(reg::kLinReg4, 0x10);
  (void)WriteRegister(reg::kResB, 63);  // bottom of the ADC range at the lowest voltage
  (void)WriteRegister(reg::kResT, 0);   // top of the ADC range at the highest voltage
  (void)WriteRegister(reg::kYukNbias, 51);
  OpenVault();
  (void)WriteRegister(reg::kNbias, 58);
  (void)WriteRegister(reg::kPrSupply, 63);
  (void)WriteRegister(reg::kAnalogOutBias, 56);
  (void)WriteRegister(reg::kVref, 48);
  (void)WriteRegister(reg::kConnectVdda, kConnectVddaOn);
  CloseVault();
  (void)WriteRegister(reg::kAmpConf, 2);  // straight row output, no amplification
  (void)WriteRegister(reg::kAdcOp, 2);
  (void)WriteRegister(reg::kAmpOp, 1);   // switched-cap amplifier off
  (void)WriteRegister(reg::kFpConf, 4);  // READROW = 1
  (void)WriteRegister(reg::kVsw, 0);
  (void)WriteRegister(reg::kHsw, 0);
  mode_ = ChipMode{};
  initialised_ = true;
}

void FireflyChip::SelectRowAndAmplify(std::uint16_t row) {
  (void)WriteRegister(reg::kRowSel, static_cast<std::uint8_t>(row));
  (void)WriteRegister(reg::kAmpOp, kAmpOpResetCaps);
  bus_.DelayUs(1);
  (void)WriteRegister(reg::kAmpOp, kAmpOpRelease);
  bus_.DelayUs(1);
  (void)WriteRegister(reg::kAmpOp, kAmpOpAmplify);
}

ChipStatus FireflyChip::Probe(ProbeResult* result) {
  if (!initialised_) return ChipStatus::kNotInitialised;
  *result = ProbeResult{};
  const std::uint8_t saved_vsw = VswPattern(mode_.bin_rows);
  const std::uint8_t saved_hsw = HswPattern(mode_.bin_cols);
  (void)WriteRegister(reg::kVsw, 0);
  (void)WriteRegister(reg::kHsw, 0);
  constexpr int n = ProbeResult::kProbePixels;
  const int first_col = (kColumns - n) / 2;
  auto read_row = [&](std::uint8_t* codes) {
    SelectRowAndAmplify(kRows / 2);
    for (int i = 0; i < n; ++i) {
      (void)WriteRegister(reg::kColSel, static_cast<std::uint8_t>(first_col + i));
      codes[i] = bus_.ReadPixel();
    }
  };
  read_row(result->before);
  read_row(result->repeat);
  (void)WriteRegister(reg::kResB, 31);
  read_row(result->after);
  (void)WriteRegister(reg::kResB, 63);
  (void)WriteRegister(reg::kVsw, saved_vsw);
  (void)WriteRegister(reg::kHsw, saved_hsw);

  bool all_equal = true;
  for (int i = 0; i < n; ++i) {
    const int d = static_cast<int>(result->before[i]) - static_cast<int>(result->after[i]);
    result->sum_abs_change_codes += d < 0 ? -d : d;
    const int r = static_cast<int>(result->before[i]) - static_cast<int>(result->repeat[i]);
    result->sum_abs_repeat_codes += r < 0 ? -r : r;
    all_equal = all_equal && result->before[i] == result->before[0] &&
                result->repeat[i] == result->before[0] && result->after[i] == result->before[0];
  }
  result->all_reads_equal = all_equal;
  if (!result->repeats()) return ChipStatus::kFloatingBus;
  return result->chip_answered() ? ChipStatus::kOk : ChipStatus::kNoChip;
}

ChipStatus FireflyChip::SetMode(const ChipMode& mode) {
  if (!initialised_) return ChipStatus::kNotInitialised;
  const ChipStatus valid = ValidateMode(mode);
  if (valid != ChipStatus::kOk) return valid;
  (void)WriteRegister(reg::kVsw, VswPattern(mode.bin_rows));
  (void)WriteRegister(reg::kHsw, HswPattern(mode.bin_cols));
  mode_ = mode;
  return ChipStatus::kOk;
}

ChipStatus FireflyChip::ReadFrame(std::uint8_t* out, std::size_t capacity) {
  if (!initialised_) return ChipStatus::kNotInitialised;
  for (std::uint16_t index = 0; index < mode_.output_rows(); ++index) {
    const ChipStatus status = ReadRow(index, out, capacity);
    if (status != ChipStatus::kOk) return status;
  }
  return ChipStatus::kOk;
}

ChipStatus FireflyChip::ReadRow(std::uint16_t index, std::uint8_t* out, std::size_t capacity) {
  if (!initialised_) return ChipStatus::kNotInitialised;
  const std::size_t n = mode_.output_pixels();
  if (capacity < n) return ChipStatus::kBufferTooSmall;
  if (index >= mode_.output_rows()) return ChipStatus::kBadMode;
  // Stored from the end: the lens turns the image by 180 deg.
  std::size_t at = n - static_cast<std::size_t>(index) * mode_.output_cols();
  SelectRowAndAmplify(static_cast<std::uint16_t>(mode_.first_row + index * mode_.bin_rows));
  for (std::uint16_t col = mode_.first_col; col < mode_.first_col + mode_.cols;
       col = static_cast<std::uint16_t>(col + mode_.bin_cols)) {
    (void)WriteRegister(reg::kColSel, static_cast<std::uint8_t>(col));
    out[--at] = bus_.ReadPixel();
  }
  return ChipStatus::kOk;
}

}  // namespace beeloop::firmware
