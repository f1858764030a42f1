/* qemu-riscv32 user mode loads the ELF's segments where they are linked; the program's own
   stack (painted by the harness) and the caller's buffers follow .bss. Segments start on their
   own pages: QEMU maps each with its own permissions, a shared page would lose one. */
ENTRY(_start)
SECTIONS
{
  . = 0x10000;
  .text : { KEEP(*(.text._start)) *(.text .text.*) }
  . = ALIGN(0x1000);
  .rodata : { *(.rodata .rodata.*) *(.srodata .srodata.*) }
  .frame_blob : ALIGN(8) { KEEP(*(.frame_blob)) }
  . = ALIGN(0x1000);
  .data : { *(.data .data.*) *(.sdata .sdata.*) }
  .bss (NOLOAD) : ALIGN(16) { *(.bss .bss.*) *(.sbss .sbss.*) *(COMMON) }
  .caller_buffers (NOLOAD) : ALIGN(16) { *(.caller_buffers) }
  .stack (NOLOAD) : ALIGN(16) { __stack_bottom = .; . += 0x10000; __stack_top = .; }
  /DISCARD/ : { *(.eh_frame*) *(.comment) }
}
