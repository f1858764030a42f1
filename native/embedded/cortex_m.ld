/* QEMU's mps2-an386 (Cortex-M4) and mps2-an500 (Cortex-M7): 4 MiB of code SRAM at 0 (the
   vector table, code, constants and the frame blob) and 4 MiB of data SRAM at 0x20000000.
   QEMU's ELF loader places .data in RAM directly; a board with flash would copy it there. */
ENTRY(reset)
MEMORY
{
  CODE (rx) : ORIGIN = 0x00000000, LENGTH = 4M
  RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
SECTIONS
{
  .vector_table : { KEEP(*(.vector_table)) } > CODE
  .text : { *(.text .text.*) } > CODE
  .rodata : ALIGN(8) { *(.rodata .rodata.*) } > CODE
  .frame_blob : ALIGN(8) { KEEP(*(.frame_blob)) } > CODE
  .data : ALIGN(8) { *(.data .data.*) } > RAM
  .bss (NOLOAD) : ALIGN(8) { __bss_start = .; *(.bss .bss.*) *(COMMON) . = ALIGN(4); __bss_end = .; } > RAM
  .caller_buffers (NOLOAD) : ALIGN(8) { *(.caller_buffers) } > RAM
  .stack (NOLOAD) : ALIGN(8) { __stack_bottom = .; . += 0x10000; __stack_top = .; } > RAM
  /DISCARD/ : { *(.ARM.exidx*) *(.ARM.extab*) *(.comment) }
}
