//! Cortex-M4F/M7 under `qemu-system-arm` (boards mps2-an386, mps2-an500): the vector table, a
//! reset handler that enables the FPU and clears .bss, and the console and the exit through Arm
//! semihosting (`bkpt 0xab`; QEMU's `-semihosting`).

core::arch::global_asm!(
    ".section .vector_table, \"a\"",
    ".word __stack_top",
    ".word reset",
    ".rept 14",
    ".word fault",
    ".endr",
    ".section .text.reset, \"ax\"",
    ".global reset",
    ".type reset, %function",
    ".thumb_func",
    "reset:",
    // CPACR: full access to CP10 and CP11 (the FPU) before any floating-point instruction.
    "    ldr r0, =0xE000ED88",
    "    ldr r1, [r0]",
    "    orr r1, r1, #0xF00000",
    "    str r1, [r0]",
    "    dsb",
    "    isb",
    "    ldr r0, =__bss_start",
    "    ldr r1, =__bss_end",
    "    movs r2, #0",
    "1:  cmp r0, r1",
    "    bhs 2f",
    "    str r2, [r0], #4",
    "    b 1b",
    "2:  bl sparsescan_main",
    "    bl sparsescan_exit",
    ".type fault, %function",
    ".thumb_func",
    "fault:",
    "    movs r0, #4",
    "    bl sparsescan_exit",
);

const SYS_WRITE0: u32 = 0x04;
const SYS_EXIT_EXTENDED: u32 = 0x20;
const ADP_STOPPED_APPLICATION_EXIT: u32 = 0x2_0026;

/// One semihosting call.
fn semihost(operation: u32, argument: usize) -> u32 {
    let result: u32;
    // SAFETY: QEMU's semihosting reads the block `argument` points to and nothing else.
    unsafe { core::arch::asm!("bkpt #0xab", inlateout("r0") operation => result, in("r1") argument, options(nostack)) };
    result
}

/// The current stack pointer.
#[inline(always)]
pub fn stack_pointer() -> usize {
    let sp: usize;
    // SAFETY: reads a register.
    unsafe { core::arch::asm!("mov {}, sp", out(reg) sp, options(nomem, nostack, preserves_flags)) };
    sp
}

/// Writes `bytes` to the host's console.
pub fn write(bytes: &[u8]) {
    let mut chunk = [0u8; 129];
    for part in bytes.chunks(128) {
        let mut len = 0;
        for (slot, &byte) in chunk.iter_mut().zip(part) {
            *slot = if byte == 0 { b'?' } else { byte };
            len += 1;
        }
        if let Some(end) = chunk.get_mut(len) {
            *end = 0;
        }
        semihost(SYS_WRITE0, chunk.as_ptr() as usize);
    }
}

/// Ends the program with `status` (SYS_EXIT_EXTENDED passes it to QEMU's exit status).
pub fn exit(status: i32) -> ! {
    let block = [ADP_STOPPED_APPLICATION_EXIT, status as u32];
    loop {
        semihost(SYS_EXIT_EXTENDED, block.as_ptr() as usize);
    }
}

/// Called by `reset` with `sparsescan_main`'s status.
#[no_mangle]
pub extern "C" fn sparsescan_exit(status: i32) -> ! {
    exit(status)
}
