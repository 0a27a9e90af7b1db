#include "beeloop/firmware/stm32f4/usart2_serial_link.hpp"

#include <initializer_list>

#include "beeloop/firmware/stm32f4/cortex_m.hpp"
#include "beeloop/firmware/stm32f4/registers.hpp"

namespace beeloop::firmware::stm32f4 {
namespace {

constexpr unsigned kTxPin = 2;  // PA2
constexpr unsigned kRxPin = 3;  // PA3

}  // namespace

void Usart2SerialLink::Init(std::uint32_t brr, bool over8, unsigned irq_priority,
                            std::uint32_t stall_cycles) {
  stall_cycles_ = stall_cycles;
  SetBits(rcc::kAhb1Enr, rcc::kAhb1EnrGpioA);
  SetBits(rcc::kApb1Enr, rcc::kApb1EnrUsart2);
  ReadAndDiscard(rcc::kApb1Enr);
  for (unsigned pin : {kTxPin, kRxPin}) {
    gpio::SetAlternateFunction(gpio::kPortA, pin, usart2::kAfUsart2);
    gpio::SetPinField2(gpio::kPortA, gpio::kOspeedr, pin, gpio::kSpeedMedium);
    gpio::SetPinField2(gpio::kPortA, gpio::kModer, pin, gpio::kModeAlternate);
  }
  // RX idles high; the pull-up keeps it there while the ST-LINK is unpowered.
  gpio::SetPinField2(gpio::kPortA, gpio::kPupdr, kRxPin, gpio::kPullUp);

  Reg(usart2::kCr1) = 0;
  Reg(usart2::kCr2) = 0;  // 1 stop bit
  Reg(usart2::kCr3) = 0;  // no flow control, no DMA
  Reg(usart2::kBrr) = brr;
  Reg(usart2::kCr1) = usart2::kCr1Ue | usart2::kCr1Te | usart2::kCr1Re | usart2::kCr1RxneIe |
                      (over8 ? usart2::kCr1Over8 : 0u);
  EnableIrq(irq::kUsart2, irq_priority);
}

int Usart2SerialLink::ReadByte() {
  std::uint8_t byte;
  return rx_.Pop(&byte) ? byte : -1;
}

void Usart2SerialLink::EnableTransmitInterrupt() {
  // The handler clears TXEIE when the ring runs dry; masking interrupts keeps
  // its read-modify-write of CR1 and this one from interleaving.
  const InterruptLock lock;
  SetBits(usart2::kCr1, usart2::kCr1TxeIe);
}

void Usart2SerialLink::Write(const std::uint8_t* data, std::size_t n) {
  std::uint32_t last_progress = CycleCount();
  while (n > 0) {
    const std::size_t queued = tx_.Push(data, n);
    data += queued;
    n -= queued;
    if (queued > 0) {
      EnableTransmitInterrupt();
      last_progress = CycleCount();
    } else if (CycleCount() - last_progress > stall_cycles_) {
      // The ring is full and the handler has drained nothing for the stall
      // bound (the transmitter stopped): give the rest up, counted, rather
      // than hang the main loop. The host sees a message fail its checks.
      tx_dropped_ += static_cast<std::uint32_t>(n);
      return;
    }
  }
}

void Usart2SerialLink::Flush() {
  const std::uint32_t start = CycleCount();
  while (!tx_.empty() || !(Reg(usart2::kSr) & usart2::kSrTc)) {
    if (CycleCount() - start > stall_cycles_) return;  // bounded: a stopped transmitter
  }
}

void Usart2SerialLink::HandleInterrupt() {
  const std::uint32_t status = Reg(usart2::kSr);
  if (status & (usart2::kSrRxne | usart2::kSrOre | usart2::kSrFe | usart2::kSrNf)) {
    // Reading SR then DR clears RXNE and the error flags. A byte with a
    // framing or noise error is kept: the message parser's CRC rejects it,
    // and dropping it could hide a delimiter.
    const auto byte = static_cast<std::uint8_t>(Reg(usart2::kDr));
    if (status & usart2::kSrOre) overrun_.fetch_add(1, std::memory_order_relaxed);
    if (status & usart2::kSrFe) framing_.fetch_add(1, std::memory_order_relaxed);
    if (status & usart2::kSrNf) noise_.fetch_add(1, std::memory_order_relaxed);
    if ((status & usart2::kSrRxne) && !rx_.Push(byte)) {
      ring_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  if ((status & usart2::kSrTxe) && (Reg(usart2::kCr1) & usart2::kCr1TxeIe)) {
    std::uint8_t byte;
    if (tx_.Pop(&byte)) {
      Reg(usart2::kDr) = byte;
    } else {
      ClearBits(usart2::kCr1, usart2::kCr1TxeIe);
    }
  }
}

UsartCounters Usart2SerialLink::counters() const {
  UsartCounters c;
  c.overrun = overrun_.load(std::memory_order_relaxed);
  c.framing = framing_.load(std::memory_order_relaxed);
  c.noise = noise_.load(std::memory_order_relaxed);
  c.ring_dropped = ring_dropped_.load(std::memory_order_relaxed);
  c.tx_dropped = tx_dropped_;
  return c;
}

}  // namespace beeloop::firmware::stm32f4
