#include "beeloop/firmware/cortex_m/stack_paint.hpp"

extern "C" {
extern std::uint32_t _estack;
extern std::uint32_t _ebss;
}

namespace beeloop::firmware::cortex_m {
namespace {

std::uintptr_t StackPointer() {
  std::uintptr_t sp;
  __asm volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

}  // namespace

void PaintStack(std::uint32_t keep_bytes) {
  auto* const end = reinterpret_cast<volatile std::uint32_t*>((StackPointer() - keep_bytes) & ~3u);
  for (volatile std::uint32_t* p = &_ebss; p < end; ++p) *p = kStackPaint;
}

std::uint32_t StackUsedBytes() {
  const volatile std::uint32_t* p = &_ebss;
  const volatile std::uint32_t* const top = &_estack;
  while (p < top && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

std::uint32_t StackSizeBytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(&_estack) -
                                    reinterpret_cast<std::uintptr_t>(&_ebss));
}

}  // namespace beeloop::firmware::cortex_m
