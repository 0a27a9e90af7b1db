#pragma once
/// SerialLink on USART2 (PA2 TX, PA3 RX, alternate function 7), which the
/// Nucleo-64 routes to its ST-LINK/V2-1: the ST-LINK's USB virtual COM port
/// (/dev/ttyACM0 on Linux) is the link to the host; no USB stack on the target.
///
/// 8N1, oversampling by 16. Both directions are interrupt-driven through
/// ByteRings: the receive ring takes what the host sends while the main loop
/// reads a frame; the transmit ring lets Write return while the bytes go out,
/// so a frame's transmission overlaps the next frame's read-out. Write blocks
/// only while the transmit ring is full.

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/firmware/stm32f4/byte_ring.hpp"

namespace beeloop::firmware::stm32f4 {

/// BRR for oversampling by 16: USARTDIV x 16 = f_pclk / baud, rounded.
[[nodiscard]] constexpr std::uint32_t UsartBrr(std::uint32_t pclk_hz, std::uint32_t baud) {
  return (pclk_hz + baud / 2) / baud;
}
/// Baud error of that BRR in parts per million.
[[nodiscard]] constexpr std::uint32_t UsartBaudErrorPpm(std::uint32_t pclk_hz, std::uint32_t baud) {
  const std::uint64_t actual_x1e6 = 1'000'000ull * pclk_hz / UsartBrr(pclk_hz, baud);
  const std::uint64_t wanted_x1e6 = 1'000'000ull * baud;
  const std::uint64_t diff =
      actual_x1e6 > wanted_x1e6 ? actual_x1e6 - wanted_x1e6 : wanted_x1e6 - actual_x1e6;
  return static_cast<std::uint32_t>(diff / baud);
}

/// BRR for oversampling by 8 (CR1.OVER8): USARTDIV = pclk / (8 baud) as
/// mantissa << 4 | fraction in eighths (bit 3 stays 0); the way to a baud
/// above pclk / 16, such as 2 Mbaud from the 16 MHz HSI.
[[nodiscard]] constexpr std::uint32_t UsartBrrOver8(std::uint32_t pclk_hz, std::uint32_t baud) {
  const std::uint32_t eighths = (pclk_hz + baud / 2) / baud;  // USARTDIV in eighths
  return ((eighths / 8) << 4) | (eighths % 8);
}

/// Error counts since Init (read from the main loop).
struct UsartCounters {
  std::uint32_t overrun = 0;       ///< a byte arrived before the last was read (ORE)
  std::uint32_t framing = 0;       ///< no stop bit where expected (FE): wrong baud or noise
  std::uint32_t noise = 0;         ///< NF
  std::uint32_t ring_dropped = 0;  ///< the receive ring was full
  std::uint32_t tx_dropped = 0;    ///< bytes given up when the transmitter stopped draining
};

class Usart2SerialLink final : public SerialLink {
 public:
  Usart2SerialLink(ByteRing& receive, ByteRing& transmit) : rx_(receive), tx_(transmit) {}

  /// Clocks GPIOA and USART2, puts PA2 / PA3 on AF7, sets `brr` (UsartBrr of
  /// APB1 and the baud, or UsartBrrOver8 with `over8`), enables TX, RX and
  /// the interrupt at `irq_priority`. `stall_cycles` bounds every wait on the
  /// transmitter (core cycles without progress before bytes are given up).
  void Init(std::uint32_t brr, bool over8, unsigned irq_priority, std::uint32_t stall_cycles);

  int ReadByte() override;
  void Write(const std::uint8_t* data, std::size_t n) override;

  /// Waits until every queued byte has left the shift register, or until
  /// the transmitter has made no progress for the stall bound.
  void Flush();

  /// Call from the USART2 interrupt handler.
  void HandleInterrupt();

  [[nodiscard]] UsartCounters counters() const;

 private:
  void EnableTransmitInterrupt();

  ByteRing& rx_;
  ByteRing& tx_;
  std::atomic<std::uint32_t> overrun_{0};
  std::atomic<std::uint32_t> framing_{0};
  std::atomic<std::uint32_t> noise_{0};
  std::atomic<std::uint32_t> ring_dropped_{0};
  std::uint32_t tx_dropped_ = 0;  ///< main loop only
  std::uint32_t stall_cycles_ = 0;
};

}  // namespace beeloop::firmware::stm32f4
