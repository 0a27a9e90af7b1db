#include "beeloop/firmware/stm32f4/system_clock.hpp"

#include "beeloop/firmware/stm32f4/registers.hpp"

namespace beeloop::firmware::stm32f4 {
namespace {

// PLL: VCO input = source / M = 2 MHz (RM0390 recommends 2 MHz to limit
// jitter), VCO = 2 MHz x N = 336 MHz (100..432), SYSCLK = VCO / P.
constexpr std::uint32_t kPllInputHz = 2'000'000;
constexpr std::uint32_t kPllN = 168;
constexpr std::uint32_t kPllP = 2;
constexpr std::uint32_t kPllQ = 7;  // 48 MHz for USB / SDIO, which this board leaves off
constexpr std::uint32_t kPllR = 2;  // F446 only (I2S / SAI / SYSCLK-via-R); reset value
static_assert(kPllInputHz * kPllN / kPllP == kSysclkHz);
static_assert(kPllInputHz * kPllN >= 100'000'000 && kPllInputHz * kPllN <= 432'000'000);
static_assert(kPllInputHz * kPllN / kPllQ == 48'000'000);
static_assert(kPclk1Hz <= 45'000'000 && kPclk2Hz <= 90'000'000);
constexpr std::uint32_t kFlashWaitStates = 5;

// HSE start-up: the ST-LINK's MCO is running before the target leaves reset,
// so ready comes at once when it is wired; the loop bounds the wait when not
// (a few ms at the 16 MHz HSI that runs out of reset).
constexpr std::uint32_t kHseReadyPolls = 50'000;

// Bounds on the other ready flags, in polls: each comes within microseconds
// (the PLL locks in about 100 us, RM0390), so a bound of a few ms at the HSI
// means the part is not working, not slow. Every poll is a few cycles.
constexpr std::uint32_t kReadyPolls = 200'000;

ClockState g_clock;

/// Polls until `ready` is true, at most kReadyPolls times.
template <typename Ready>
bool WaitFor(Ready ready) {
  for (std::uint32_t i = 0; i < kReadyPolls; ++i) {
    if (ready()) return true;
  }
  return false;
}

bool StartHseBypass() {
  ClearBits(rcc::kCr, rcc::kCrHseOn);
  SetBits(rcc::kCr, rcc::kCrHseByp);  // HSEBYP may only change while HSE is off
  SetBits(rcc::kCr, rcc::kCrHseOn);
  for (std::uint32_t i = 0; i < kHseReadyPolls; ++i) {
    if (Reg(rcc::kCr) & rcc::kCrHseRdy) return true;
  }
  ClearBits(rcc::kCr, rcc::kCrHseOn);
  ClearBits(rcc::kCr, rcc::kCrHseByp);
  return false;
}

}  // namespace

const ClockState& ConfigureSystemClock() {
  // Regulator scale 1 (168 MHz without over-drive); VOS takes effect when the
  // PLL turns on, and may only be written while it is off.
  SetBits(rcc::kApb1Enr, rcc::kApb1EnrPwr);
  ReadAndDiscard(rcc::kApb1Enr);  // read back: the enable takes two cycles to reach PWR
  ModifyBits(pwr::kCr, pwr::kCrVosMask, pwr::kCrVosScale1);

  // The HSI runs out of reset; a part whose HSI never reports ready has no
  // clock to fall back to, so the wait is bounded and the start goes on.
  SetBits(rcc::kCr, rcc::kCrHsiOn);
  (void)WaitFor([] { return (Reg(rcc::kCr) & rcc::kCrHsiRdy) != 0; });
  const bool hse = StartHseBypass();
  g_clock = ClockState{};
  g_clock.source = hse ? ClockSource::kExternal : ClockSource::kInternal;
  if (!hse) g_clock.flags |= kClockExternalFailed;
  const std::uint32_t pll_m = (hse ? kHseHz : kHsiHz) / kPllInputHz;

  ClearBits(rcc::kCr, rcc::kCrPllOn);
  const bool pll_off = WaitFor([] { return (Reg(rcc::kCr) & rcc::kCrPllRdy) == 0; });
  Reg(rcc::kPllCfgr) = (pll_m << rcc::kPllMShift) | (kPllN << rcc::kPllNShift) |
                       (((kPllP / 2) - 1) << rcc::kPllPShift) | (hse ? rcc::kPllSrcHse : 0u) |
                       (kPllQ << rcc::kPllQShift) | (kPllR << rcc::kPllRShift);
  SetBits(rcc::kCr, rcc::kCrPllOn);
  const bool locked = pll_off && WaitFor([] { return (Reg(rcc::kCr) & rcc::kCrPllRdy) != 0; });
  if (!locked) {
    // Stay on the HSI, every bus undivided (their reset state): slower, but
    // the link still runs (2 Mbaud by oversampling 8, main.cpp) and says so.
    ClearBits(rcc::kCr, rcc::kCrPllOn);
    g_clock.source = ClockSource::kInternalNoPll;
    g_clock.flags |= kClockPllFailed;
    return g_clock;
  }

  // Wait states before the faster clock; confirm by reading back (RM0390,
  // "Increasing the CPU frequency"). Without them the core must not speed up.
  Reg(flash::kAcr) = kFlashWaitStates | flash::kAcrPrefetch | flash::kAcrICache | flash::kAcrDCache;
  if (!WaitFor([] { return (Reg(flash::kAcr) & flash::kAcrLatencyMask) == kFlashWaitStates; })) {
    ClearBits(rcc::kCr, rcc::kCrPllOn);
    g_clock.source = ClockSource::kInternalNoPll;
    g_clock.flags |= kClockSwitchFailed;
    return g_clock;
  }

  // Bus prescalers before the switch, so that APB1 / APB2 never run too fast.
  ModifyBits(rcc::kCfgr, rcc::kCfgrHpreMask | rcc::kCfgrPpre1Mask | rcc::kCfgrPpre2Mask,
             rcc::kCfgrPpre1Div4 | rcc::kCfgrPpre2Div2);
  ModifyBits(rcc::kCfgr, rcc::kCfgrSwMask, rcc::kCfgrSwPllP);
  if (!WaitFor([] { return (Reg(rcc::kCfgr) & rcc::kCfgrSwsMask) == rcc::kCfgrSwsPllP; })) {
    // Still on the HSI with the buses divided for 168 MHz: undo the dividers.
    ModifyBits(rcc::kCfgr, rcc::kCfgrSwMask, 0u);
    ModifyBits(rcc::kCfgr, rcc::kCfgrHpreMask | rcc::kCfgrPpre1Mask | rcc::kCfgrPpre2Mask, 0u);
    ClearBits(rcc::kCr, rcc::kCrPllOn);
    g_clock.source = ClockSource::kInternalNoPll;
    g_clock.flags |= kClockSwitchFailed;
    return g_clock;
  }
  g_clock.sysclk_hz = kSysclkHz;
  g_clock.pclk1_hz = kPclk1Hz;
  g_clock.apb1_timer_hz = kApb1TimerHz;
  return g_clock;
}

const ClockState& system_clock() { return g_clock; }

}  // namespace beeloop::firmware::stm32f4
