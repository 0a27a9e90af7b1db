#include <cstdint>

#include "beeloop/firmware/cortex_m/runtime.hpp"
#include "beeloop/firmware/cortex_m/stack_paint.hpp"

extern "C" {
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
}

namespace beeloop::firmware::cortex_m {
namespace {

void RunInitArray(InitFunction* begin, InitFunction* end) {
  for (InitFunction* f = begin; f != end; ++f) (*f)();
}

}  // namespace

void EnableFpu() {
  auto* const cpacr = reinterpret_cast<volatile std::uint32_t*>(0xE000'ED88u);
  *cpacr = *cpacr | (0xFu << 20);
  __asm volatile("dsb\n\tisb" : : : "memory");
}

void InitialiseMemory() {
  // Word copies: the linker script aligns these bounds to 4 bytes.
  const std::uint32_t* src = &_sidata;
  for (std::uint32_t* dst = &_sdata; dst != &_edata; ++dst, ++src) *dst = *src;
  for (std::uint32_t* dst = &_sbss; dst != &_ebss; ++dst) *dst = 0;
  PaintStack();  // the kStatus message's stack high-water mark
}

void RunStaticConstructors() {
  RunInitArray(__preinit_array_start, __preinit_array_end);
  RunInitArray(__init_array_start, __init_array_end);
}

}  // namespace beeloop::firmware::cortex_m

extern "C" void DefaultHandler() {
  for (;;) {
  }
}

// The C++ runtime pieces a freestanding link asks for.
extern "C" void __cxa_pure_virtual() {
  for (;;) {
  }
}
