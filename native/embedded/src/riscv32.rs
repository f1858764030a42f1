//! riscv32imc under `qemu-riscv32` (Linux user mode): `_start` on the program's own stack, the
//! console and the exit through the Linux system calls `write` (64) and `exit` (93).

core::arch::global_asm!(
    ".section .text._start, \"ax\"",
    ".global _start",
    "_start:",
    "    la sp, __stack_top",
    "    call sparsescan_main",
    "    li a7, 93",
    "    ecall",
);

/// The current stack pointer.
#[inline(always)]
pub fn stack_pointer() -> usize {
    let sp: usize;
    // SAFETY: reads a register.
    unsafe { core::arch::asm!("mv {}, sp", out(reg) sp, options(nomem, nostack, preserves_flags)) };
    sp
}

/// Writes `bytes` to standard output.
pub fn write(bytes: &[u8]) {
    let mut rest = bytes;
    while !rest.is_empty() {
        let written: isize;
        // SAFETY: write(1, ptr, len) reads `rest` only.
        unsafe {
            core::arch::asm!("ecall", in("a7") 64, inlateout("a0") 1isize => written,
                             in("a1") rest.as_ptr(), in("a2") rest.len(), options(nostack, readonly));
        }
        if written <= 0 {
            return;
        }
        rest = rest.get(written as usize..).unwrap_or(&[]);
    }
}

/// Ends the program with `status`.
pub fn exit(status: i32) -> ! {
    loop {
        // SAFETY: exit(status) does not return.
        unsafe { core::arch::asm!("ecall", in("a7") 93, in("a0") status, options(nostack, nomem)) };
    }
}
