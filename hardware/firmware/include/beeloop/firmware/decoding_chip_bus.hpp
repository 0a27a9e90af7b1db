#pragma once
/// A ChipBus without the analog chip behind it, for a board that has none
/// (QEMU's mps2-an386) and for tests of the firmware core: it decodes the
/// register writes as the chip does, and a subclass answers pixel reads
/// from the selected row and column. A byte with bit 7 set selects a
/// register and the next byte writes it; ROWSEL and COLSEL span four
/// addresses each, whose low two bits are the value's top two.
///
/// Portable and freestanding, like chip_bus.hpp.

#include <cstdint>

#include "beeloop/firmware/chip_bus.hpp"
#include "beeloop/firmware/firefly_registers.hpp"

namespace beeloop::firmware {

class DecodingChipBus : public ChipBus {
 public:
  void WriteByte(std::uint8_t byte) final {
    if (byte & 0x80) {
      field_ = byte & 0x7F;
      return;
    }
    const int base = field_ & ~3;
    if (base == reg::kRowSel) row_ = ((field_ & 3) << 6) | byte;
    if (base == reg::kColSel) col_ = ((field_ & 3) << 6) | byte;
    if (field_ == reg::kResB) resb_ = byte;
  }
  void DelayUs(std::uint32_t) override {}

 protected:
  ~DecodingChipBus() = default;
  /// The pixel the last ROWSEL and COLSEL writes select.
  [[nodiscard]] int row() const { return row_; }
  [[nodiscard]] int col() const { return col_; }
  /// The ADC's range bias (ResB); the power-up probe steps it from 63.
  [[nodiscard]] int resb() const { return resb_; }

 private:
  int field_ = 0;
  int row_ = 0;
  int col_ = 0;
  int resb_ = 63;
};

}  // namespace beeloop::firmware
