#pragma once
/// The chip bus of a board without a FireflySmall (QEMU's mps2-an386): a
/// software chip behind the bus protocol the chip layer speaks. It decodes
/// register writes as the chip does (DecodingChipBus) and answers each pixel
/// read with a fixed texture of the selected row and column, at full
/// contrast with ResB at 63 and at half below it, so that the power-up probe
/// finds a chip that responds. Binning is not modelled (the selected pixel is
/// read). It exercises everything on the board but the analog chip: the
/// protocol, the read-out's rows, the status.

#include <cstdint>

#include "beeloop/firmware/decoding_chip_bus.hpp"

namespace beeloop::firmware::mps2 {

class SyntheticChipBus final : public DecodingChipBus {
 public:
  std::uint8_t ReadPixel() override {
    // Two gratings and a cross term: gradients along both axes everywhere.
    const int r = row(), c = col();
    const int v = (r * r) / 8 + (c * c) / 16 + 3 * r * c / 32;
    const int code = 32 + (v & 0x7F) + ((r + c) & 0x3F);
    return static_cast<std::uint8_t>(resb() == 63 ? code : code / 2);
  }
};

}  // namespace beeloop::firmware::mps2
