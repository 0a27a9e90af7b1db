#pragma once
/// The clock tree of the NUCLEO-F446RE target: 168 MHz core from the PLL.
///
/// 168 MHz rather than the F446's 180 MHz because 180 needs the regulator's
/// over-drive mode and, more to the point, because 168 MHz gives an APB1 clock
/// of 42 MHz from which USART2 divides 2 Mbaud exactly (42 MHz / 2 Mbaud = 21).
///
///   PLL input 2 MHz (HSE 8 MHz / 4, or HSI 16 MHz / 8), VCO 336 MHz (x168),
///   SYSCLK = VCO / 2 = 168 MHz, PLL48 = VCO / 7 = 48 MHz (USB; unused),
///   AHB / 1 = 168 MHz, APB1 / 4 = 42 MHz (max 45), APB2 / 2 = 84 MHz (max 90),
///   timers on APB1 at 2 x 42 = 84 MHz, flash 5 wait states (RM0390 table for
///   150 < HCLK <= 180 MHz at 2.7-3.6 V), regulator scale 1.
///
/// The Nucleo's HSE is the 8 MHz MCO of its ST-LINK, fed in bypass mode
/// (UM1724, "HSE clock"; whether it is wired depends on the board revision's
/// solder bridges). The ST-LINK's clock comes from a crystal, so it is
/// preferred; when no HSE appears within a few ms, the PLL runs from the
/// factory-trimmed 16 MHz HSI (+-1 % at 25 C), still inside a UART
/// receiver's tolerance.

#include <cstdint>

#include "beeloop/firmware/protocol.hpp"

namespace beeloop::firmware::stm32f4 {

inline constexpr std::uint32_t kHseHz = 8'000'000;
inline constexpr std::uint32_t kHsiHz = 16'000'000;
inline constexpr std::uint32_t kSysclkHz = 168'000'000;
inline constexpr std::uint32_t kHclkHz = kSysclkHz;
inline constexpr std::uint32_t kPclk1Hz = kHclkHz / 4;
inline constexpr std::uint32_t kPclk2Hz = kHclkHz / 2;
/// Timers on a divided APB bus run at twice the bus clock (RM0390, "Clocks").
inline constexpr std::uint32_t kApb1TimerHz = 2 * kPclk1Hz;
inline constexpr std::uint32_t kCyclesPerUs = kSysclkHz / 1'000'000;

/// The clocks the core and buses run at after ConfigureSystemClock: the
/// planned kSysclkHz tree, or, when the PLL did not lock (or the switch to
/// it did not happen) within its bound, the 16 MHz HSI with every bus
/// undivided. `flags` holds firmware::kClock*Failed bits (protocol.hpp).
struct ClockState {
  /// kExternal: HSE bypass through the PLL; kInternal: the HSI through the
  /// PLL; kInternalNoPll: the HSI alone (the protocol's names, as kStatus
  /// reports them).
  ClockSource source = ClockSource::kInternal;
  std::uint8_t flags = 0;
  std::uint32_t sysclk_hz = kHsiHz;
  std::uint32_t pclk1_hz = kHsiHz;
  std::uint32_t apb1_timer_hz = kHsiHz;
};

/// Brings the core to kSysclkHz: regulator scale 1, PLL from HSE bypass (or
/// HSI when no HSE shows up), flash wait states and caches, bus prescalers,
/// then the switch to the PLL. Every wait on a ready flag is bounded: a
/// missing HSE falls back to the HSI, a PLL that does not lock leaves the
/// core on the HSI at 16 MHz, and the result says which (the kStatus
/// message reports it). Called once from the reset handler.
const ClockState& ConfigureSystemClock();

/// What ConfigureSystemClock chose.
[[nodiscard]] const ClockState& system_clock();

}  // namespace beeloop::firmware::stm32f4
