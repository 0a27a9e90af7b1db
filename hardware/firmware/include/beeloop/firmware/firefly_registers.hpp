#pragma once
/// Register map of the Centeye FireflySmall and the two-byte bus write, as
/// Centeye's public ARM firmware drives the chip (ArduEye-ARM-Firmware,
/// app/Firefly.h and app/VisionChip.cpp; docs/hardware.md cites each fact).
///
/// A register write is two bytes on the 8-bit data bus, each latched by a CS
/// pulse with WNR high:
///   byte 1: 0x80 | (addr + ((value >> 6) & 3))   bit 7 set: "address byte"
///   byte 2: value & 0x3F                          bit 7 clear: "data byte"
/// The two high value bits are added into the address, so a register that
/// takes 8-bit values (COLSEL, ROWSEL, HSW, VSW) spans four address codes,
/// and a 6-bit register given a value above 63 would land on its neighbour:
/// EncodeWrite refuses that.
///
/// Portable and freestanding (no exceptions, no heap): this header is
/// compiled into the microcontroller firmware as well as the host.

#include <cstdint>

#include "beeloop/core/firefly_array.hpp"

namespace beeloop::firmware {

namespace reg {
// Vaulted biases: written only while the bias-switch vault is open.
inline constexpr std::uint8_t kNbias = 0x00;
inline constexpr std::uint8_t kVref = 0x01;
inline constexpr std::uint8_t kNbias2 = 0x02;
inline constexpr std::uint8_t kPrSupply = 0x03;
inline constexpr std::uint8_t kAnalogOutBias = 0x04;
// Row amplifier and focal plane.
inline constexpr std::uint8_t kAmpConf = 0x08;
inline constexpr std::uint8_t kAmpOp = 0x09;
inline constexpr std::uint8_t kFpConf = 0x0A;
inline constexpr std::uint8_t kColSel = 0x10;  ///< 8-bit: spans 0x10-0x13
// ADC configuration: RESB / REST set the bottom / top of the ADC range.
inline constexpr std::uint8_t kAdcOp = 0x18;
inline constexpr std::uint8_t kResB = 0x19;
inline constexpr std::uint8_t kResT = 0x1A;
inline constexpr std::uint8_t kYukNbias = 0x1B;
// The vault: CONNECTVDDA turns the bias generators on; BIASSWITCH1-3 take keys.
inline constexpr std::uint8_t kConnectVdda = 0x1C;
inline constexpr std::uint8_t kBiasSwitch1 = 0x1D;
inline constexpr std::uint8_t kBiasSwitch2 = 0x1E;
inline constexpr std::uint8_t kBiasSwitch3 = 0x1F;
// Focal plane selection and binning switches (8-bit, four codes each).
inline constexpr std::uint8_t kRowSel = 0x20;
inline constexpr std::uint8_t kHsw = 0x28;
inline constexpr std::uint8_t kVsw = 0x30;
// Linear regulators for the analog supply.
inline constexpr std::uint8_t kLinReg1 = 0x38;
inline constexpr std::uint8_t kLinReg2 = 0x39;
inline constexpr std::uint8_t kLinReg3 = 0x3A;
inline constexpr std::uint8_t kLinReg4 = 0x3B;
}  // namespace reg

/// The three keys that open the vault (BIASSWITCH1-3); any other value closes it.
inline constexpr std::uint8_t kVaultKeys[3] = {12, 21, 22};
/// CONNECTVDDA's lowest three bits must read 010 to turn the bias generators on.
inline constexpr std::uint8_t kConnectVddaOn = 2;

/// Row amplifier sequence after ROWSEL, about 1 us apart: connect the caps to
/// VREF and short the inverter, release it, connect the caps to the column output.
inline constexpr std::uint8_t kAmpOpResetCaps = 42;
inline constexpr std::uint8_t kAmpOpRelease = 41;
inline constexpr std::uint8_t kAmpOpAmplify = 21;

/// Physical array and binning network (paper Section II-B-1), shared with the
/// sensor model (beeloop/core/firefly_array.hpp).
inline constexpr int kRows = firefly::kRows;
inline constexpr int kColumns = firefly::kColumns;
inline constexpr int kSwitchGroup = firefly::kSwitchGroup;
using firefly::IsBinningFactor;

/// True for the registers that take 8-bit values and span four address codes.
[[nodiscard]] constexpr bool IsWideRegister(std::uint8_t addr) {
  return addr == reg::kColSel || addr == reg::kRowSel || addr == reg::kHsw || addr == reg::kVsw;
}

/// True for the biases that the chip accepts only while the vault is open.
[[nodiscard]] constexpr bool IsVaultedRegister(std::uint8_t addr) {
  return addr <= reg::kAnalogOutBias || addr == reg::kConnectVdda;
}

struct BusWrite {
  std::uint8_t address_byte = 0;
  std::uint8_t data_byte = 0;
};

/// The two bus bytes of one register write. Returns false (and writes nothing)
/// when `value` does not fit the register: above 63 for a 6-bit register.
[[nodiscard]] constexpr bool EncodeWrite(std::uint8_t addr, std::uint8_t value, BusWrite* out) {
  if (addr > 0x7F - 3 || (!IsWideRegister(addr) && value > 0x3F)) return false;
  out->address_byte = static_cast<std::uint8_t>(0x80 | (addr + ((value >> 6) & 0x03)));
  out->data_byte = static_cast<std::uint8_t>(value & 0x3F);
  return true;
}

/// VSW pattern for M-row superpixels: bit k (0..6) shorts row k to row k + 1
/// inside each group of 8 rows. Firefly.cpp: 2 -> 0x55, 4 -> 0x77, 8 -> 0x7F.
[[nodiscard]] constexpr std::uint8_t VswPattern(int bin_rows) {
  switch (bin_rows) {
    case 1:
      return 0x00;
    case 2:
      return 0x55;
    case 4:
      return 0x77;
    case 8:
      return 0x7F;
    default:
      return 0xFF;  // not a mode; callers check IsBinningFactor first
  }
}

/// HSW pattern for N-column superpixels: bit k (1..7) shorts column k - 1 to
/// column k inside each group of 8. Firefly.cpp: 2 -> 0xAA, 4 -> 0xEE, 8 -> 0xFE.
[[nodiscard]] constexpr std::uint8_t HswPattern(int bin_cols) {
  if (!IsBinningFactor(bin_cols)) return 0xFF;  // not a mode (0xFE would be 8 columns)
  return static_cast<std::uint8_t>(VswPattern(bin_cols) << 1);
}

}  // namespace beeloop::firmware
