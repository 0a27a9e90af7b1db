#pragma once
/// The few STM32F446 and Cortex-M4 registers this board uses. Addresses and
/// bit positions are from ST's reference manual RM0390 (STM32F446xx; the
/// chapter is named at each block: "memory map" for the base addresses, the
/// "register map" table at the end of each peripheral chapter for offsets)
/// and from Arm's Cortex-M4 Devices Generic User Guide for the core
/// peripherals. No vendor header: only what the board needs, by name.
///
/// Registers are reached as `Reg(address)`; the helpers spell read-modify-
/// write out, because C++20 deprecates compound assignment to volatile.

#include <cstdint>

namespace beeloop::firmware::stm32f4 {

using Address = std::uintptr_t;

[[nodiscard]] inline volatile std::uint32_t& Reg(Address address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}
/// A read whose value is not needed (a read-back after a clock enable, a
/// read that clears a flag): `(void)Reg(a)` would not access the register.
inline void ReadAndDiscard(Address address) {
  const std::uint32_t value = Reg(address);
  (void)value;
}
inline void SetBits(Address address, std::uint32_t bits) { Reg(address) = Reg(address) | bits; }
inline void ClearBits(Address address, std::uint32_t bits) { Reg(address) = Reg(address) & ~bits; }
inline void ModifyBits(Address address, std::uint32_t clear, std::uint32_t set) {
  Reg(address) = (Reg(address) & ~clear) | set;
}
[[nodiscard]] constexpr std::uint32_t Bit(unsigned n) { return 1u << n; }

/// RM0390, "Reset and clock control (RCC)".
namespace rcc {
inline constexpr Address kBase = 0x4002'3800;
inline constexpr Address kCr = kBase + 0x00;
inline constexpr Address kPllCfgr = kBase + 0x04;
inline constexpr Address kCfgr = kBase + 0x08;
inline constexpr Address kAhb1Enr = kBase + 0x30;
inline constexpr Address kApb1Enr = kBase + 0x40;
inline constexpr Address kApb2Enr = kBase + 0x44;

inline constexpr std::uint32_t kCrHsiOn = Bit(0);
inline constexpr std::uint32_t kCrHsiRdy = Bit(1);
inline constexpr std::uint32_t kCrHseOn = Bit(16);
inline constexpr std::uint32_t kCrHseRdy = Bit(17);
inline constexpr std::uint32_t kCrHseByp = Bit(18);
inline constexpr std::uint32_t kCrPllOn = Bit(24);
inline constexpr std::uint32_t kCrPllRdy = Bit(25);

// PLLCFGR fields: M [5:0], N [14:6], P [17:16] (0 -> /2), source [22] (1 = HSE),
// Q [27:24], R [30:28] (F446 only; must stay >= 2).
inline constexpr unsigned kPllMShift = 0;
inline constexpr unsigned kPllNShift = 6;
inline constexpr unsigned kPllPShift = 16;
inline constexpr std::uint32_t kPllSrcHse = Bit(22);
inline constexpr unsigned kPllQShift = 24;
inline constexpr unsigned kPllRShift = 28;

// CFGR fields: SW [1:0], SWS [3:2], HPRE [7:4], PPRE1 [12:10], PPRE2 [15:13].
inline constexpr std::uint32_t kCfgrSwMask = 0x3u << 0;
inline constexpr std::uint32_t kCfgrSwPllP = 0x2u << 0;
inline constexpr std::uint32_t kCfgrSwsMask = 0x3u << 2;
inline constexpr std::uint32_t kCfgrSwsPllP = 0x2u << 2;
inline constexpr std::uint32_t kCfgrHpreMask = 0xFu << 4;
inline constexpr std::uint32_t kCfgrPpre1Mask = 0x7u << 10;
inline constexpr std::uint32_t kCfgrPpre1Div4 = 0x5u << 10;
inline constexpr std::uint32_t kCfgrPpre2Mask = 0x7u << 13;
inline constexpr std::uint32_t kCfgrPpre2Div2 = 0x4u << 13;

inline constexpr std::uint32_t kAhb1EnrGpioA = Bit(0);
inline constexpr std::uint32_t kAhb1EnrGpioB = Bit(1);
inline constexpr std::uint32_t kAhb1EnrGpioC = Bit(2);
inline constexpr std::uint32_t kApb1EnrTim2 = Bit(0);
inline constexpr std::uint32_t kApb1EnrUsart2 = Bit(17);
inline constexpr std::uint32_t kApb1EnrPwr = Bit(28);
inline constexpr std::uint32_t kApb2EnrAdc1 = Bit(8);
}  // namespace rcc

/// RM0390, "Power controller (PWR)": VOS [15:14] = 11 is regulator scale 1.
namespace pwr {
inline constexpr Address kCr = 0x4000'7000;
inline constexpr std::uint32_t kCrVosMask = 0x3u << 14;
inline constexpr std::uint32_t kCrVosScale1 = 0x3u << 14;
}  // namespace pwr

/// RM0390, "Embedded Flash memory interface": ACR.
namespace flash {
inline constexpr Address kAcr = 0x4002'3C00;
inline constexpr std::uint32_t kAcrLatencyMask = 0xFu;
inline constexpr std::uint32_t kAcrPrefetch = Bit(8);
inline constexpr std::uint32_t kAcrICache = Bit(9);
inline constexpr std::uint32_t kAcrDCache = Bit(10);
}  // namespace flash

/// RM0390, "General-purpose I/Os (GPIO)": one register block per port.
namespace gpio {
inline constexpr Address kPortA = 0x4002'0000;
inline constexpr Address kPortB = 0x4002'0400;
inline constexpr Address kPortC = 0x4002'0800;
inline constexpr Address kModer = 0x00;  ///< 2 bits a pin: 00 input, 01 output, 10 AF, 11 analog
inline constexpr Address kOtyper = 0x04;
inline constexpr Address kOspeedr = 0x08;  ///< 2 bits a pin: 00 low .. 11 very high
inline constexpr Address kPupdr = 0x0C;    ///< 2 bits a pin: 00 none, 01 up, 10 down
inline constexpr Address kIdr = 0x10;
inline constexpr Address kOdr = 0x14;
inline constexpr Address kBsrr = 0x18;  ///< low half sets pins, high half resets them
inline constexpr Address kAfrl = 0x20;  ///< 4 bits a pin, pins 0-7
inline constexpr Address kAfrh = 0x24;  ///< pins 8-15

inline constexpr std::uint32_t kModeInput = 0x0;
inline constexpr std::uint32_t kModeOutput = 0x1;
inline constexpr std::uint32_t kModeAlternate = 0x2;
inline constexpr std::uint32_t kModeAnalog = 0x3;
inline constexpr std::uint32_t kSpeedMedium = 0x1;
inline constexpr std::uint32_t kPullUp = 0x1;
inline constexpr std::uint32_t kPullDown = 0x2;

/// Writes the 2-bit field of `pin` in a MODER / OSPEEDR / PUPDR register.
inline void SetPinField2(Address port, Address reg, unsigned pin, std::uint32_t value) {
  ModifyBits(port + reg, 0x3u << (2 * pin), value << (2 * pin));
}
inline void SetAlternateFunction(Address port, unsigned pin, std::uint32_t af) {
  const Address reg = port + (pin < 8 ? kAfrl : kAfrh);
  const unsigned shift = 4 * (pin % 8);
  ModifyBits(reg, 0xFu << shift, af << shift);
}
}  // namespace gpio

/// RM0390, "General-purpose timers (TIM2 to TIM5)": TIM2 has a 32-bit counter.
namespace tim2 {
inline constexpr Address kBase = 0x4000'0000;
inline constexpr Address kCr1 = kBase + 0x00;
inline constexpr Address kDier = kBase + 0x0C;
inline constexpr Address kSr = kBase + 0x10;
inline constexpr Address kEgr = kBase + 0x14;
inline constexpr Address kCnt = kBase + 0x24;
inline constexpr Address kPsc = kBase + 0x28;
inline constexpr Address kArr = kBase + 0x2C;
inline constexpr std::uint32_t kCr1Cen = Bit(0);
inline constexpr std::uint32_t kCr1Urs = Bit(2);  ///< only an overflow raises the update flag
inline constexpr std::uint32_t kDierUie = Bit(0);
inline constexpr std::uint32_t kSrUif = Bit(0);
inline constexpr std::uint32_t kEgrUg = Bit(0);
}  // namespace tim2

/// RM0390, "Universal synchronous/asynchronous receiver transmitter (USART)".
namespace usart2 {
inline constexpr Address kBase = 0x4000'4400;
inline constexpr Address kSr = kBase + 0x00;
inline constexpr Address kDr = kBase + 0x04;
inline constexpr Address kBrr = kBase + 0x08;
inline constexpr Address kCr1 = kBase + 0x0C;
inline constexpr Address kCr2 = kBase + 0x10;
inline constexpr Address kCr3 = kBase + 0x14;
inline constexpr std::uint32_t kSrPe = Bit(0);
inline constexpr std::uint32_t kSrFe = Bit(1);
inline constexpr std::uint32_t kSrNf = Bit(2);
inline constexpr std::uint32_t kSrOre = Bit(3);
inline constexpr std::uint32_t kSrRxne = Bit(5);
inline constexpr std::uint32_t kSrTc = Bit(6);
inline constexpr std::uint32_t kSrTxe = Bit(7);
inline constexpr std::uint32_t kCr1Re = Bit(2);
inline constexpr std::uint32_t kCr1Te = Bit(3);
inline constexpr std::uint32_t kCr1RxneIe = Bit(5);
inline constexpr std::uint32_t kCr1TxeIe = Bit(7);
inline constexpr std::uint32_t kCr1Ue = Bit(13);
inline constexpr std::uint32_t kCr1Over8 = Bit(15);  ///< oversampling by 8: twice the top rate
inline constexpr std::uint32_t kAfUsart2 = 7;  ///< PA2 / PA3 alternate function (datasheet table)
}  // namespace usart2

/// RM0390, "Analog-to-digital converter (ADC)": ADC1 and the common block.
namespace adc1 {
inline constexpr Address kBase = 0x4001'2000;
inline constexpr Address kSr = kBase + 0x00;
inline constexpr Address kCr1 = kBase + 0x04;
inline constexpr Address kCr2 = kBase + 0x08;
inline constexpr Address kSmpr2 = kBase + 0x10;  ///< 3 bits a channel, channels 0-9
inline constexpr Address kSqr1 = kBase + 0x2C;   ///< L [23:20]: conversions - 1
inline constexpr Address kSqr3 = kBase + 0x34;   ///< SQ1 [4:0]: first channel
inline constexpr Address kDr = kBase + 0x4C;
inline constexpr Address kCommonCcr = kBase + 0x300 + 0x04;
inline constexpr std::uint32_t kSrEoc = Bit(1);
inline constexpr std::uint32_t kSrOvr = Bit(5);
inline constexpr std::uint32_t kCr2Adon = Bit(0);
inline constexpr std::uint32_t kCr2SwStart = Bit(30);
inline constexpr std::uint32_t kCcrAdcPreMask = 0x3u << 16;
inline constexpr std::uint32_t kCcrAdcPreDiv4 = 0x1u << 16;
/// SMPR codes: 0 = 3 cycles, 1 = 15, 2 = 28, 3 = 56, 4 = 84, 5 = 112, 6 = 144, 7 = 480.
inline constexpr std::uint32_t kSample15Cycles = 1;
}  // namespace adc1

/// Cortex-M4 core peripherals (Arm Cortex-M4 Devices Generic User Guide).
namespace core {
inline constexpr Address kScbVtor = 0xE000'ED08;
inline constexpr Address kScbCpacr = 0xE000'ED88;  ///< CP10 / CP11 access [23:20]
inline constexpr std::uint32_t kCpacrFpuFull = 0xFu << 20;
inline constexpr Address kDemcr = 0xE000'EDFC;  ///< debug exception and monitor control
inline constexpr std::uint32_t kDemcrTrcEna = Bit(24);
inline constexpr Address kDwtCtrl = 0xE000'1000;
inline constexpr Address kDwtCyccnt = 0xE000'1004;
inline constexpr std::uint32_t kDwtCtrlCycCntEna = Bit(0);
inline constexpr Address kNvicIser = 0xE000'E100;  ///< one set-enable bit per IRQ, 32 a word
inline constexpr Address kNvicIpr = 0xE000'E400;   ///< one priority byte per IRQ
/// STM32F4 implements the top 4 priority bits: 16 levels, 0 the most urgent.
inline constexpr unsigned kNvicPriorityShift = 4;
}  // namespace core

/// Interrupt numbers (position in the vector table after the 16 exceptions),
/// RM0390, "Interrupts and events", vector table.
namespace irq {
inline constexpr unsigned kTim2 = 28;
inline constexpr unsigned kUsart2 = 38;
/// The F446's vector table has 97 interrupt entries (0 .. 96).
inline constexpr unsigned kCount = 97;
}  // namespace irq

}  // namespace beeloop::firmware::stm32f4
