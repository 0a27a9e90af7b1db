// The bridge-board firmware on QEMU's mps2-an386: the firmware core served
// over CMSDK APB UART0 (QEMU's first -serial: a pty for the host's drivers),
// timed by CMSDK APB timer 0, with a synthetic chip on its bus. Everything is
// polled and in static storage.
//
// The core's cycle counter: QEMU models no DWT cycle counter, so the board
// counts timer 0's ticks. Timer 0 runs at the 25 MHz system clock of QEMU's
// model; under `-icount shift=0` (one instruction per nanosecond of virtual
// time) a tick is 40 instructions, and the count reported is ticks x 40:
// the instructions, to 40.

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "beeloop/firmware/cortex_m/stack_paint.hpp"
#include "beeloop/firmware/firmware_core.hpp"
#include "synthetic_chip_bus.hpp"

namespace {

using namespace beeloop::firmware;
using mps2::SyntheticChipBus;

volatile std::uint32_t& Reg(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

constexpr std::uint32_t kSystemClockHz = 25'000'000;  // QEMU's mps2 SYSCLK
constexpr std::uint32_t kInstructionsPerTick = 1'000'000'000 / kSystemClockHz;  // -icount shift=0

/// CMSDK APB UART (ARM DDI 0479, 4.2): DATA, STATE (bit 0 TX full, bit 1 RX
/// full), CTRL (bit 0 TX enable, bit 1 RX enable), BAUDDIV (>= 16).
class CmsdkUart final : public SerialLink {
 public:
  static constexpr std::uintptr_t kUart0 = 0x40004000;
  static constexpr std::uint32_t kBaud = 115200;  // QEMU's pty does not pace to it

  void Init() {
    Reg(kUart0 + 0x10) = kSystemClockHz / kBaud;
    Reg(kUart0 + 0x08) = 0x3;
  }
  int ReadByte() override {
    if ((Reg(kUart0 + 0x04) & 0x2) == 0) return -1;
    return static_cast<int>(Reg(kUart0 + 0x00) & 0xFF);
  }
  void Write(const std::uint8_t* data, std::size_t n) override {
    for (std::size_t i = 0; i < n; ++i) {
      while (Reg(kUart0 + 0x04) & 0x1) {
      }
      Reg(kUart0 + 0x00) = data[i];
    }
  }
};

/// CMSDK APB timer 0 (ARM DDI 0479, 4.3), free-running down from 2^32 - 1
/// at the system clock; polled often enough (every pass of the loop) to
/// extend to 64 bits (it wraps every 171 s).
class CmsdkTimerClock final : public MicrosClock, public CycleCounter {
 public:
  static constexpr std::uintptr_t kTimer0 = 0x40000000;

  void Init() {
    Reg(kTimer0 + 0x00) = 0;  // stop
    Reg(kTimer0 + 0x08) = 0xFFFFFFFFu;
    Reg(kTimer0 + 0x04) = 0xFFFFFFFFu;
    Reg(kTimer0 + 0x00) = 1;  // enable, no interrupt
    last_ = Reg(kTimer0 + 0x04);
  }
  std::uint64_t MicrosNow() override { return Ticks() / (kSystemClockHz / 1'000'000); }
  std::uint32_t Cycles() override {
    return static_cast<std::uint32_t>(Ticks() * kInstructionsPerTick);
  }

 private:
  std::uint64_t Ticks() {
    const std::uint32_t now = Reg(kTimer0 + 0x04);
    ticks_ += static_cast<std::uint32_t>(last_ - now);  // counts down; wrap-safe
    last_ = now;
    return ticks_;
  }
  std::uint32_t last_ = 0;
  std::uint64_t ticks_ = 0;
};

/// kStatus: the stack's high-water mark and the clock; no UART or ADC counters.
class BoardStatus final : public BoardStatusSource {
 public:
  void FillStatus(StatusPayload* s) override {
    s->stack_used_bytes = cortex_m::StackUsedBytes();
    s->stack_size_bytes = cortex_m::StackSizeBytes();
    s->core_clock_hz = kSystemClockHz;
  }
};

constexpr char kBoardName[] = "qemu-mps2-an386";
static_assert(sizeof kBoardName <= 16, "IdentifyPayload::board holds 15 characters");

FullChipBuffers g_buffers;

CmsdkUart g_serial;
CmsdkTimerClock g_clock;
SyntheticChipBus g_bus;
BoardStatus g_status;

FirmwareCore g_core(BoardHal{.bus = &g_bus,
                             .serial = &g_serial,
                             .clock = &g_clock,
                             .board_name = kBoardName,
                             .link_baud = 0,  // a pty: no line rate to agree on
                             .status = &g_status,
                             .cycles = &g_clock,
                             .cycles_are_instructions = true},
                    g_buffers.View());

static_assert(std::is_trivially_destructible_v<FirmwareCore> &&
                  std::is_trivially_destructible_v<CmsdkUart> &&
                  std::is_trivially_destructible_v<CmsdkTimerClock> &&
                  std::is_trivially_destructible_v<SyntheticChipBus> &&
                  std::is_trivially_destructible_v<BoardStatus>,
              "a board object with a destructor needs atexit support the image does not have");

}  // namespace

int main() {
  g_clock.Init();
  g_serial.Init();
  g_core.PowerUp();
  for (;;) g_core.Poll();
}
