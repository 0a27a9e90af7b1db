// Reset and exception entry for the STM32F446: the vector table, the reset
// handler (FPU on, .data copied, .bss zeroed, clocks, static constructors,
// main) and the C++ runtime hooks a freestanding link needs.
//
// The linker script (stm32f446re.ld) places .isr_vector at 0x08000000 and
// defines _estack, _sidata / _sdata / _edata, _sbss / _ebss and the
// __preinit_array / __init_array bounds used here.

#include <array>
#include <cstdint>

#include "beeloop/firmware/cortex_m/stack_paint.hpp"
#include "beeloop/firmware/stm32f4/cortex_m.hpp"
#include "beeloop/firmware/stm32f4/registers.hpp"
#include "beeloop/firmware/stm32f4/system_clock.hpp"

namespace stm32f4 = beeloop::firmware::stm32f4;

extern "C" {
extern std::uint32_t _estack;
extern std::uint32_t _sidata;
extern std::uint32_t _sdata;
extern std::uint32_t _edata;
extern std::uint32_t _sbss;
extern std::uint32_t _ebss;
using InitFunction = void (*)();
extern InitFunction __preinit_array_start[];
extern InitFunction __preinit_array_end[];
extern InitFunction __init_array_start[];
extern InitFunction __init_array_end[];

[[noreturn]] void ResetHandler();
[[noreturn]] void DefaultHandler();
[[noreturn]] void HardFaultHandler();
// Defined by the board's main.cpp, next to the objects they serve.
void Tim2IrqHandler();
void Usart2IrqHandler();
}

int main();

namespace {

using Handler = void (*)();

/// Cortex-M vector table: initial stack pointer, 15 exception entries, then
/// the F446's interrupts (RM0390, vector table).
struct VectorTable {
  const void* initial_stack;
  Handler exceptions[15];
  std::array<Handler, stm32f4::irq::kCount> irqs;
};

constexpr std::array<Handler, stm32f4::irq::kCount> MakeIrqTable() {
  std::array<Handler, stm32f4::irq::kCount> table{};
  for (Handler& h : table) h = DefaultHandler;
  table[stm32f4::irq::kTim2] = Tim2IrqHandler;
  table[stm32f4::irq::kUsart2] = Usart2IrqHandler;
  return table;
}

void EnableFpu() {
  // CP10 and CP11 full access; must come before any floating-point instruction.
  stm32f4::SetBits(stm32f4::core::kScbCpacr, stm32f4::core::kCpacrFpuFull);
  stm32f4::DataSyncBarrier();
  stm32f4::InstructionSyncBarrier();
}

void RunInitArray(InitFunction* begin, InitFunction* end) {
  for (InitFunction* f = begin; f != end; ++f) (*f)();
}

}  // namespace

// Constant-initialised, so it is emitted as data in .isr_vector; `used`
// keeps it through --gc-sections (the linker script KEEPs the section too).
extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable g_vector_table = {
    &_estack,
    {
        ResetHandler,      // Reset
        DefaultHandler,    // NMI
        HardFaultHandler,  // HardFault
        DefaultHandler,    // MemManage
        DefaultHandler,    // BusFault
        DefaultHandler,    // UsageFault
        nullptr,           // reserved x4
        nullptr, nullptr, nullptr,
        DefaultHandler,  // SVCall
        DefaultHandler,  // DebugMonitor
        nullptr,         // reserved
        DefaultHandler,  // PendSV
        DefaultHandler,  // SysTick
    },
    MakeIrqTable(),
};

extern "C" void ResetHandler() {
  EnableFpu();
  // Word copies: the linker script aligns these bounds to 4 bytes.
  const std::uint32_t* src = &_sidata;
  for (std::uint32_t* dst = &_sdata; dst != &_edata; ++dst, ++src) *dst = *src;
  for (std::uint32_t* dst = &_sbss; dst != &_ebss; ++dst) *dst = 0;
  beeloop::firmware::cortex_m::PaintStack();  // the kStatus message's stack high-water mark
  // VTOR resets to 0, where the boot pins alias flash; say so explicitly.
  stm32f4::Reg(stm32f4::core::kScbVtor) = reinterpret_cast<std::uintptr_t>(&g_vector_table);
  stm32f4::EnableCycleCounter();
  (void)stm32f4::ConfigureSystemClock();
  RunInitArray(__preinit_array_start, __preinit_array_end);
  RunInitArray(__init_array_start, __init_array_end);
  // Calling main is what a hosted C runtime's _start does too; the board has none.
  (void)main();
  for (;;) {
  }
}

// A fault or an unexpected interrupt parks the core where a debugger finds it
// (`bt` in gdb shows the handler; the stacked PC tells where it came from).
extern "C" void DefaultHandler() {
  for (;;) {
  }
}
extern "C" void HardFaultHandler() {
  for (;;) {
  }
}

// The C++ runtime pieces a freestanding link asks for.
extern "C" void __cxa_pure_virtual() {
  for (;;) {
  }
}
