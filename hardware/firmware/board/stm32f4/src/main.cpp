// The NUCLEO-F446RE bridge: the portable FirmwareCore wired to this board's
// HAL (GPIO + ADC chip bus, TIM2 microsecond clock, USART2 to the ST-LINK's
// virtual COM port), all in static storage: no heap.
//
// The reset handler (startup.cpp) has set the clocks and run the static
// constructors before main; the constructors only store pointers, and main
// brings the peripherals up.

#include <cstdint>
#include <type_traits>

#include "beeloop/firmware/cortex_m/stack_paint.hpp"
#include "beeloop/firmware/firmware_core.hpp"
#include "beeloop/firmware/stm32f4/byte_ring.hpp"
#include "beeloop/firmware/stm32f4/cortex_m.hpp"
#include "beeloop/firmware/stm32f4/gpio_adc_chip_bus.hpp"
#include "beeloop/firmware/stm32f4/registers.hpp"
#include "beeloop/firmware/stm32f4/system_clock.hpp"
#include "beeloop/firmware/stm32f4/tim2_micros_clock.hpp"
#include "beeloop/firmware/stm32f4/usart2_serial_link.hpp"

// The link's rate is agreed in protocol.hpp (BEELOOP_LINK_BAUD); a board
// built for another rate reports it at identify, and the host checks it.
#ifndef BEELOOP_STM32F4_BAUD
#define BEELOOP_STM32F4_BAUD BEELOOP_LINK_BAUD
#endif

namespace {

using namespace beeloop::firmware;
using namespace beeloop::firmware::stm32f4;

/// 2 Mbaud: Linux's termios offers it (B2000000), and it is below the
/// ST-LINK/V2-1's reported ceiling of 2.25 Mbaud (= 36 MHz / 16, so its
/// USART clock divides 2 Mbaud exactly too). 42 MHz / 21 gives it here with
/// no error. hardware/firmware/README.md has the link budget.
constexpr std::uint32_t kBaud = BEELOOP_STM32F4_BAUD;
constexpr std::uint32_t kUsartBrr = UsartBrr(kPclk1Hz, kBaud);
static_assert(kUsartBrr >= 16, "baud above APB1 / 16: use oversampling by 8 or a lower baud");
static_assert(UsartBaudErrorPpm(kPclk1Hz, kBaud) <= 10'000,
              "baud rate more than 1 % off at APB1 = 42 MHz: pick another BEELOOP_STM32F4_BAUD");
// On the HSI alone (the PLL did not lock) APB1 is 16 MHz: 2 Mbaud needs
// oversampling by 8, which divides it exactly (USARTDIV 1).
static_assert(UsartBrrOver8(kHsiHz, kBaud) == 0x10 || kBaud != 2'000'000);

// The transmitter's stall bound: 20 ms of no progress at the planned clock,
// about 40 frames of bytes at 2 Mbaud: a USART that stopped, not a slow one.
constexpr std::uint32_t kTxStallCycles = 20 * 1000 * kCyclesPerUs;

// The USART's interrupt outranks the timer's: at 2 Mbaud a byte comes every 5 us.
constexpr unsigned kUsartIrqPriority = 1;
constexpr unsigned kTim2IrqPriority = 2;

constexpr char kBoardName[] = "nucleo-f446re";
static_assert(sizeof kBoardName <= 16, "IdentifyPayload::board holds 15 characters");

/// LD2, the Nucleo's green user LED (PA5, Arduino D13): on when the power-up
/// probe saw the chip, blinking at ~2 Hz when it did not.
constexpr Address kLedPort = gpio::kPortA;
constexpr unsigned kLedPin = 5;

// The receive ring takes what the host sends during a frame read-out or a
// flow (commands, and a co-processor frame as it streams in); the transmit
// ring holds a whole 2 x 2 binned frame four times over and nearly all of a
// full-resolution one. The message buffer holds the largest co-processor
// frame (128 x 128); the flow's previous frame, a whole chip frame.
std::uint8_t g_receive_ring_storage[1024];
std::uint8_t g_transmit_ring_storage[32 * 1024];
FullChipBuffers g_buffers;

ByteRing g_receive_ring(g_receive_ring_storage);
ByteRing g_transmit_ring(g_transmit_ring_storage);
Tim2MicrosClock g_clock;
GpioAdcChipBus g_bus;
Usart2SerialLink g_serial(g_receive_ring, g_transmit_ring);

/// kStatus's board fields: the USART's counters, the bus's ADC timeouts,
/// the clock ConfigureSystemClock ended on, and the painted stack's mark.
class BoardStatus final : public BoardStatusSource {
 public:
  void FillStatus(StatusPayload* s) override {
    const UsartCounters c = g_serial.counters();
    s->serial_overruns = c.overrun;
    s->serial_line_errors = c.framing + c.noise;
    s->serial_rx_dropped = c.ring_dropped;
    s->serial_tx_dropped = c.tx_dropped;
    s->adc_timeouts = g_bus.adc_timeouts();
    s->stack_used_bytes = cortex_m::StackUsedBytes();
    s->stack_size_bytes = cortex_m::StackSizeBytes();
    const ClockState& clock = system_clock();
    s->core_clock_hz = clock.sysclk_hz;
    s->clock_source = clock.source;
    s->clock_flags = clock.flags;
  }
};
BoardStatus g_status;

/// kFlow's cost: the DWT cycle counter (started by the bus's strobe timing).
class DwtCycles final : public CycleCounter {
 public:
  std::uint32_t Cycles() override { return CycleCount(); }
};
DwtCycles g_cycles;

FirmwareCore g_core(BoardHal{.bus = &g_bus,
                             .serial = &g_serial,
                             .clock = &g_clock,
                             .board_name = kBoardName,
                             .link_baud = kBaud,
                             .status = &g_status,
                             .cycles = &g_cycles},
                    g_buffers.View());

// No destructor may need registering: a freestanding image never exits, and
// a non-trivial one would pull in __cxa_atexit and __dso_handle.
static_assert(std::is_trivially_destructible_v<FirmwareCore> &&
                  std::is_trivially_destructible_v<Usart2SerialLink> &&
                  std::is_trivially_destructible_v<GpioAdcChipBus> &&
                  std::is_trivially_destructible_v<Tim2MicrosClock> &&
                  std::is_trivially_destructible_v<BoardStatus> &&
                  std::is_trivially_destructible_v<DwtCycles>,
              "a board object with a destructor needs atexit support the image does not have");

void InitLed() {
  SetBits(rcc::kAhb1Enr, rcc::kAhb1EnrGpioA);
  ReadAndDiscard(rcc::kAhb1Enr);
  gpio::SetPinField2(kLedPort, gpio::kModer, kLedPin, gpio::kModeOutput);
}

void SetLed(bool on) { Reg(kLedPort + gpio::kBsrr) = on ? Bit(kLedPin) : Bit(kLedPin) << 16; }

}  // namespace

extern "C" void Tim2IrqHandler() { g_clock.HandleInterrupt(); }
extern "C" void Usart2IrqHandler() { g_serial.HandleInterrupt(); }

int main() {
  InitLed();
  // The clocks ConfigureSystemClock ended on: the planned tree, or the HSI
  // alone when the PLL failed (the delays in cycles then run long, never short).
  const ClockState& clock = system_clock();
  const bool planned = clock.sysclk_hz == kSysclkHz;
  g_clock.Init(clock.apb1_timer_hz, kTim2IrqPriority);
  g_bus.Init();
  g_serial.Init(planned ? kUsartBrr : UsartBrrOver8(clock.pclk1_hz, kBaud), !planned,
                kUsartIrqPriority, kTxStallCycles);

  g_core.PowerUp();
  const bool chip_answered = g_core.probe_status() == ChipStatus::kOk;
  SetLed(chip_answered);

  for (;;) {
    g_core.Poll();
    if (!chip_answered) SetLed((g_clock.MicrosNow() >> 18) & 1);  // 2^18 us: ~0.26 s
  }
}
