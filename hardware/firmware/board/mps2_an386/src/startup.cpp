// Reset and exception entry for QEMU's mps2-an386: the vector table at
// 0x00000000 (where QEMU loads the image and the core reads its initial SP
// and reset vector) and the reset handler, of the steps every board shares
// (beeloop/firmware/cortex_m/runtime.hpp). The board uses no interrupts: its
// UART and timer are polled.

#include <cstdint>

#include "beeloop/firmware/cortex_m/runtime.hpp"

extern "C" {
extern std::uint32_t _estack;
[[noreturn]] void ResetHandler();
}

int main();

namespace {

using Handler = void (*)();

struct VectorTable {
  const void* initial_stack;
  Handler exceptions[15];
};

}  // namespace

extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable g_vector_table = {
    &_estack,
    {ResetHandler, DefaultHandler, DefaultHandler, DefaultHandler, DefaultHandler, DefaultHandler,
     nullptr, nullptr, nullptr, nullptr, DefaultHandler, DefaultHandler, nullptr, DefaultHandler,
     DefaultHandler},
};

extern "C" void ResetHandler() {
  namespace cortex_m = beeloop::firmware::cortex_m;
  cortex_m::EnableFpu();
  cortex_m::InitialiseMemory();
  cortex_m::RunStaticConstructors();
  (void)main();
  for (;;) {
  }
}
