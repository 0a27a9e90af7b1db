#pragma once
/// The stack's high-water mark, by painting: at reset every word between the
/// end of .bss and the stack pointer is set to kStackPaint, and the deepest
/// word that no longer holds it is as far as the stack has reached. The
/// stack grows down from _estack towards _ebss (stm32f446re.ld).

#include <cstdint>

namespace beeloop::firmware::cortex_m {

inline constexpr std::uint32_t kStackPaint = 0xA5A5'A5A5u;

/// Paints the free stack; call from the reset handler after .bss is zeroed,
/// before anything deep runs. `keep_bytes` below the current stack pointer
/// are left alone (the caller's own frame).
void PaintStack(std::uint32_t keep_bytes = 64);

/// Bytes of stack used at most since PaintStack (a painted word that was
/// overwritten with the paint value itself reads as unused: a lower bound).
[[nodiscard]] std::uint32_t StackUsedBytes();

/// The stack's room: _estack - _ebss.
[[nodiscard]] std::uint32_t StackSizeBytes();

}  // namespace beeloop::firmware::cortex_m
