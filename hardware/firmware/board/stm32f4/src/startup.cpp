// Reset and exception entry for the STM32F446: the vector table and the
// reset handler (FPU on, .data copied, .bss zeroed, clocks, static
// constructors, main), of the steps every board shares
// (beeloop/firmware/cortex_m/runtime.hpp) and this part's own.
//
// The linker script (stm32f446re.ld) places .isr_vector at 0x08000000 and
// defines _estack.

#include <array>
#include <cstdint>

#include "beeloop/firmware/cortex_m/runtime.hpp"
#include "beeloop/firmware/stm32f4/cortex_m.hpp"
#include "beeloop/firmware/stm32f4/registers.hpp"
#include "beeloop/firmware/stm32f4/system_clock.hpp"

namespace stm32f4 = beeloop::firmware::stm32f4;

extern "C" {
extern std::uint32_t _estack;

[[noreturn]] void ResetHandler();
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
  namespace cortex_m = beeloop::firmware::cortex_m;
  cortex_m::EnableFpu();
  cortex_m::InitialiseMemory();
  // VTOR resets to 0, where the boot pins alias flash; say so explicitly.
  stm32f4::Reg(stm32f4::core::kScbVtor) = reinterpret_cast<std::uintptr_t>(&g_vector_table);
  stm32f4::EnableCycleCounter();
  (void)stm32f4::ConfigureSystemClock();
  cortex_m::RunStaticConstructors();
  // Calling main is what a hosted C runtime's _start does too; the board has none.
  (void)main();
  for (;;) {
  }
}

// Parks the core like DefaultHandler, under its own name for the debugger.
extern "C" void HardFaultHandler() {
  for (;;) {
  }
}
