/* Linker script for the STM32F446RE (NUCLEO-F446RE): 512 KiB flash at
 * 0x08000000, 128 KiB SRAM (SRAM1 112 KiB + SRAM2 16 KiB, contiguous) at
 * 0x20000000 (RM0390, memory map). The stack starts at the top of SRAM and
 * grows down towards .bss; the ASSERT below keeps _min_stack_bytes free. */

ENTRY(ResetHandler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

_estack = ORIGIN(RAM) + LENGTH(RAM);
_min_stack_bytes = 4K;

INCLUDE cortex_m_sections.ld
