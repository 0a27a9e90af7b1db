/* Linker script for QEMU's mps2-an386 (ARM's MPS2 board with the AN386
 * Cortex-M4 image): 4 MiB of SSRAM at 0x00000000, where QEMU loads the image
 * and the core finds its vector table, taken as the image's read-only
 * "flash", and 4 MiB at 0x20000000 for data and the stack (AN386's memory map,
 * as QEMU models it). */

ENTRY(ResetHandler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

_estack = ORIGIN(RAM) + LENGTH(RAM);
_min_stack_bytes = 16K;

INCLUDE cortex_m_sections.ld
