//! Picks the target's linker script, names the frame blob the harness embeds, and adds the
//! panic-path check's probe when `SPARSESCAN_EMBEDDED_PANIC_PROBE` is set.

use std::env;
use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let arch = env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
    let script = match arch.as_str() {
        "riscv32" => "riscv32.ld",
        "arm" => "cortex_m.ld",
        other => panic!("sparsescan-embedded builds for riscv32imc-unknown-none-elf or thumbv7em-none-eabihf, not {other:?}"),
    };
    println!("cargo:rustc-link-arg=-T{}", manifest.join(script).display());
    println!("cargo:rerun-if-changed={script}");
    let blob = env::var_os("SPARSESCAN_EMBEDDED_BLOB")
        .map(PathBuf::from)
        .unwrap_or_else(|| manifest.join("target").join("art.blob"));
    if !blob.is_file() {
        panic!(
            "SPARSESCAN_EMBEDDED_BLOB: no frame blob at {}; write it with native/embedded/frame_blob.py",
            blob.display()
        );
    }
    println!("cargo:rustc-env=SPARSESCAN_EMBEDDED_BLOB={}", blob.display());
    println!("cargo:rerun-if-changed={}", blob.display());
    println!("cargo:rerun-if-env-changed=SPARSESCAN_EMBEDDED_BLOB");
    // The panic-path check's test of itself: an entry point that keeps a panic (src/main.rs).
    println!("cargo:rustc-check-cfg=cfg(panic_probe)");
    println!("cargo:rerun-if-env-changed=SPARSESCAN_EMBEDDED_PANIC_PROBE");
    if env::var_os("SPARSESCAN_EMBEDDED_PANIC_PROBE").is_some() {
        println!("cargo:rustc-cfg=panic_probe");
    }
}
