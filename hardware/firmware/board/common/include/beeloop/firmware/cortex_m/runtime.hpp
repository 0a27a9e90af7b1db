#pragma once
/// The reset handler's steps that every Cortex-M4F board shares, and the
/// C++ runtime hooks a freestanding link asks for. A board's reset handler
/// calls, in order: EnableFpu, InitialiseMemory, its own set-up (clocks, the
/// vector table's address), RunStaticConstructors, then main. The linker
/// script (board/common/cortex_m_sections.ld) defines the symbols used.

namespace beeloop::firmware::cortex_m {

/// SCB CPACR: CP10 and CP11 full access; before any floating-point instruction.
void EnableFpu();

/// Copies .data from flash, zeroes .bss and paints the free stack (PaintStack).
void InitialiseMemory();

/// Runs the .preinit_array and .init_array entries (static constructors).
void RunStaticConstructors();

}  // namespace beeloop::firmware::cortex_m

/// A fault or an unexpected interrupt parks the core where a debugger finds
/// it (`bt` in gdb shows the handler; the stacked PC tells where it came from).
extern "C" [[noreturn]] void DefaultHandler();
