// Reset and exception entry for QEMU's mps2-an386: the vector table at
// 0x00000000 (where QEMU loads the image and the core reads its initial SP
// and reset vector), the reset handler (FPU on, .data copied, .bss zeroed,
// the stack painted, static constructors, main) and the C++ runtime hooks a
// freestanding link needs. The board uses no interrupts: its UART and timer
// are polled.

#include <cstdint>

#include "beeloop/firmware/cortex_m/stack_paint.hpp"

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
}

int main();

namespace {

using Handler = void (*)();

struct VectorTable {
  const void* initial_stack;
  Handler exceptions[15];
};

/// SCB CPACR: CP10 and CP11 full access, before any floating-point instruction.
void EnableFpu() {
  auto* const cpacr = reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u);
  *cpacr = *cpacr | (0xFu << 20);
  __asm volatile("dsb\n\tisb" : : : "memory");
}

void RunInitArray(InitFunction* begin, InitFunction* end) {
  for (InitFunction* f = begin; f != end; ++f) (*f)();
}

}  // namespace

extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable g_vector_table = {
    &_estack,
    {ResetHandler, DefaultHandler, DefaultHandler, DefaultHandler, DefaultHandler, DefaultHandler,
     nullptr, nullptr, nullptr, nullptr, DefaultHandler, DefaultHandler, nullptr, DefaultHandler,
     DefaultHandler},
};

extern "C" void ResetHandler() {
  EnableFpu();
  const std::uint32_t* src = &_sidata;
  for (std::uint32_t* dst = &_sdata; dst != &_edata; ++dst, ++src) *dst = *src;
  for (std::uint32_t* dst = &_sbss; dst != &_ebss; ++dst) *dst = 0;
  beeloop::firmware::cortex_m::PaintStack();
  RunInitArray(__preinit_array_start, __preinit_array_end);
  RunInitArray(__init_array_start, __init_array_end);
  (void)main();
  for (;;) {
  }
}

extern "C" void DefaultHandler() {
  for (;;) {
  }
}

extern "C" void __cxa_pure_virtual() {
  for (;;) {
  }
}
