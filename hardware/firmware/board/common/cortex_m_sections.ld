/* The sections of a beeloop bridge-board image on a Cortex-M, shared by the
 * boards' linker scripts (INCLUDEd after their MEMORY, _estack and
 * _min_stack_bytes): the vector table and code in FLASH, .data copied from
 * FLASH to RAM at reset, .bss in RAM, and the stack from _estack down
 * towards .bss. */

SECTIONS
{
  /* The core reads the initial SP and the reset vector from the start of flash. */
  .isr_vector :
  {
    . = ALIGN(4);
    KEEP(*(.isr_vector))
    . = ALIGN(4);
  } > FLASH

  .text :
  {
    . = ALIGN(4);
    *(.text .text.* .gnu.linkonce.t.*)
    *(.glue_7) *(.glue_7t)
    *(.rodata .rodata.* .gnu.linkonce.r.*)
    KEEP(*(.init))
    KEEP(*(.fini))
    . = ALIGN(4);
  } > FLASH

  /* Unwind tables: empty for -fno-exceptions code, present in some libgcc objects. */
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  /* Static constructors, run by ResetHandler (startup.cpp). */
  .preinit_array :
  {
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array*))
    __preinit_array_end = .;
  } > FLASH
  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > FLASH
  /* Destructors never run: the image does not exit. */
  .fini_array :
  {
    . = ALIGN(4);
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array*))
  } > FLASH

  /* Initialised data: stored in flash after the code, copied to RAM at reset. */
  _sidata = LOADADDR(.data);
  .data :
  {
    . = ALIGN(4);
    _sdata = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    _sbss = .;
    *(.bss .bss.* .gnu.linkonce.b.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* newlib's _sbrk (nosys) starts the heap here; nothing here allocates. */
  PROVIDE(end = _ebss);
  PROVIDE(_end = _ebss);

  ASSERT(_ebss + _min_stack_bytes <= _estack, "RAM overflow: .data + .bss leave less than _min_stack_bytes of stack")

  .ARM.attributes 0 : { *(.ARM.attributes) }
}
