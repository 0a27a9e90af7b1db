#pragma once
/// The chip bus of a board without a FireflySmall (QEMU's mps2-an386): a
/// software chip behind the bus protocol the chip layer speaks. It decodes
/// register writes as the chip does (a byte with bit 7 set selects a
/// register, the next byte writes it; ROWSEL and COLSEL span four addresses
/// each) and answers each pixel read with a fixed texture of the selected
/// row and column, at full contrast with ResB at 63 and at half below it, so
/// that the power-up probe finds a chip that responds. Binning is not
/// modelled (the selected pixel is read). It exercises everything on the
/// board but the analog chip: the protocol, the read-out's rows, the status.

#include <cstdint>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/firmware/firefly_registers.hpp"

namespace beeloop::firmware::mps2 {

class SyntheticChipBus final : public ChipBus {
 public:
  void WriteByte(std::uint8_t byte) override {
    if (byte & 0x80) {
      field_ = byte & 0x7F;
      return;
    }
    const int base = field_ & ~3;
    if (base == reg::kRowSel) row_ = ((field_ & 3) << 6) | byte;
    if (base == reg::kColSel) col_ = ((field_ & 3) << 6) | byte;
    if (field_ == reg::kResB) resb_ = byte;
  }
  std::uint8_t ReadPixel() override {
    // Two gratings and a cross term: gradients along both axes everywhere.
    const int v = (row_ * row_) / 8 + (col_ * col_) / 16 + 3 * row_ * col_ / 32;
    const int code = 32 + (v & 0x7F) + ((row_ + col_) & 0x3F);
    return static_cast<std::uint8_t>(resb_ == 63 ? code : code / 2);
  }
  void DelayUs(std::uint32_t) override {}

 private:
  int field_ = 0;
  int row_ = 0;
  int col_ = 0;
  int resb_ = 63;
};

}  // namespace beeloop::firmware::mps2
