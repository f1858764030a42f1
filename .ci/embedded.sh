#!/usr/bin/env bash
# The kernel on a LiDAR controller's class of processor (docs/kernel.md, "On a controller"):
# installs Debian's Rust toolchain with the core library's source, lld and QEMU (when missing),
# builds the kernel crate for each embedded target, builds the bare-metal harness
# (native/embedded) with the Art frame and the host kernel's patterns, checks that no kernel
# entry point allocates or reaches a panic (none may: there is no allow list), and runs the
# harness under QEMU, which fails on any pattern that differs from the host's by one bit.
#
# Needs the project's virtual environment with the host kernel (make test builds it) and
# SPARSESCAN_DATA. Run as root on a fresh machine (apt-get); about a minute of CPU per target.
# `make embedded` runs it; benchmarks/bench_embedded.py counts instructions on what it built.
set -euo pipefail
cd "$(dirname "$0")/.."
export SPARSESCAN_DATA="${SPARSESCAN_DATA:-$(cd .. && pwd)/shared/data}"
PYTHON="${PYTHON:-.venv/bin/python}"
TARGETS=(riscv32imc-unknown-none-elf thumbv7em-none-eabihf)
LLD=ld.lld-22

step() { printf '\n--- %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

step "toolchain: Debian's rustc/cargo 1.96 with rust-src, lld 22, QEMU"
# A rustup toolchain has no rust-src offline, and -Zbuild-std=core needs it: Debian's has.
if [ ! -d /usr/lib/rustlib/src/rust/library/core ] || ! command -v "$LLD" >/dev/null \
   || ! command -v qemu-riscv32 >/dev/null || ! command -v qemu-system-arm >/dev/null \
   || ! command -v llvm-objdump >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    rustc-web cargo-web rust-web-src lld-22 qemu-user qemu-system-arm llvm >/dev/null
fi
export PATH="/usr/bin:$PATH" RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1
export CARGO_TARGET_RISCV32IMC_UNKNOWN_NONE_ELF_LINKER="$LLD" CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER="$LLD"
BUILD=(cargo build --release -Zbuild-std=core)
rustc --version

for target in "${TARGETS[@]}"; do
  step "kernel crate for $target"
  (cd native && "${BUILD[@]}" --target "$target" -p sparsescan-kernel)
done

step "frame blob: the Art disparity and the host kernel's patterns"
"$PYTHON" native/embedded/frame_blob.py --data "$SPARSESCAN_DATA" --out native/embedded/target/art.blob

for target in "${TARGETS[@]}"; do
  step "harness for $target"
  (cd native/embedded && "${BUILD[@]}" --target "$target")
  elf="native/embedded/target/$target/release/sparsescan-embedded"
  llvm-size -A -d "$elf" | grep -E '^\.(text|rodata|data|bss|frame_blob|caller_buffers|stack) '
  "$PYTHON" native/embedded/panic_paths.py --objdump llvm-objdump "$elf"
done

step "harness under qemu-riscv32 (RV32IMC, Linux user mode)"
out=$(mktemp)
qemu-riscv32 native/embedded/target/riscv32imc-unknown-none-elf/release/sparsescan-embedded >"$out" \
  || { grep -E '^(check .* MISMATCH|first difference|result)' "$out"; exit 1; }
grep -E '^result' "$out"

step "the checks can fail: a harness with one expected S2 index's bit flipped and a panicking probe"
# One build for both self-tests: the corrupted blob must make the run exit 1, and the probe
# entry point (api_panic_probe, an unbounded index) must make the panic-path walk exit 1.
"$PYTHON" native/embedded/frame_blob.py --data "$SPARSESCAN_DATA" --out native/embedded/target/corrupt.blob --corrupt >/dev/null
(cd native/embedded && SPARSESCAN_EMBEDDED_BLOB="$PWD/target/corrupt.blob" SPARSESCAN_EMBEDDED_PANIC_PROBE=1 \
  CARGO_TARGET_DIR=target/corrupt "${BUILD[@]}" --target riscv32imc-unknown-none-elf)
corrupt=native/embedded/target/corrupt/riscv32imc-unknown-none-elf/release/sparsescan-embedded
status=0
"$PYTHON" native/embedded/panic_paths.py --objdump llvm-objdump "$corrupt" >"$out" || status=$?
if [ "$status" -ne 1 ] || ! grep -q 'PANIC: api_panic_probe -> .*panic_bounds_check' "$out"; then
  cat "$out"; echo "the panic-path walk did not report the probe's panic (exit $status)"; exit 1
fi
grep -E 'api_panic_probe|PANIC' "$out"
status=0
qemu-riscv32 "$corrupt" >"$out" || status=$?
if [ "$status" -ne 1 ] || ! grep -q 'S2 MISMATCH' "$out"; then
  echo "the harness did not refuse a corrupted pattern (exit $status)"; exit 1
fi
grep -E '^(check .* MISMATCH|first difference)' "$out"

step "harness under qemu-system-arm (Cortex-M4F, board mps2-an386, semihosting)"
qemu-system-arm -M mps2-an386 -nographic -monitor none -serial none -chardev stdio,id=console \
  -semihosting-config enable=on,target=native,chardev=console \
  -kernel native/embedded/target/thumbv7em-none-eabihf/release/sparsescan-embedded >"$out" \
  || { grep -E '^(check .* MISMATCH|first difference|result)' "$out"; exit 1; }
grep -E '^result' "$out"

# The same target with the Cortex-M7's double-precision FPU (target-cpu=cortex-m7): binary64 in
# hardware, the case most favourable to the paper's estimate that a stock core offers.
step "harness for Cortex-M7 (thumbv7em, target-cpu=cortex-m7) under qemu-system-arm mps2-an500"
(cd native/embedded && CARGO_TARGET_DIR=target/cortex-m7 RUSTFLAGS="-C target-cpu=cortex-m7" \
  "${BUILD[@]}" --target thumbv7em-none-eabihf)
m7=native/embedded/target/cortex-m7/thumbv7em-none-eabihf/release/sparsescan-embedded
# No panic-path walk for this tuning: its code branches through registers (bx rN, jump tables)
# that the walk cannot follow; the two issue targets above are walked.
llvm-size -A -d "$m7" | grep -E '^\.(text|rodata|data|bss|frame_blob|caller_buffers|stack) '
qemu-system-arm -M mps2-an500 -nographic -monitor none -serial none -chardev stdio,id=console \
  -semihosting-config enable=on,target=native,chardev=console -kernel "$m7" >"$out" \
  || { grep -E '^(check .* MISMATCH|first difference|result)' "$out"; exit 1; }
grep -E '^result' "$out"
rm -f "$out"
