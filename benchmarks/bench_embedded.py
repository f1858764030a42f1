"""Instructions per frame of the kernel on the embedded targets, counted under QEMU.

Runs the bare-metal harness (native/embedded, built by ``.ci/embedded.sh``) once per target with
QEMU's translation and execution logs (``-d in_asm,exec,nochain``): each executed translation
block is weighted by its number of guest instructions, and the instructions between the
harness's two trace marks are summed per kernel call. The harness names each call (``count CASE
STAGE``) in the order of the intervals; the empty interval ``marks empty`` (the marks' own
cost) is subtracted from every count. Instruction counts are exact and deterministic, so one run
per target suffices; what they imply in time depends on the cycles per instruction (CPI) assumed,
printed beside them.

    python benchmarks/bench_embedded.py [--json FILE] [--timing]

``--timing`` adds the timing model's pilot sample rate (``sparsescan timing ... --order streaming
--json`` on Art), against which the streaming sampler's instructions per incoming pilot sample
are compared.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import threading
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Iterable

ROOT = Path(__file__).resolve().parent.parent
HARNESS = ROOT / "native" / "embedded" / "target"


@dataclass(frozen=True)
class Target:
    name: str
    triple: str
    cpu: str
    clock_hz: float
    clock_note: str
    command: tuple[str, ...]

    build_dir: str = ""

    @property
    def elf(self) -> Path:
        return HARNESS / self.build_dir / self.triple / "release" / "sparsescan-embedded"


#: The targets, and a typical clock of a controller of each class (an assumption, stated).
TARGETS = (
    Target("riscv32imc", "riscv32imc-unknown-none-elf", "RV32IMC, no FPU (binary64 in software)", 160e6,
           "160 MHz (e.g. ESP32-C3)", ("qemu-riscv32",)),
    Target("cortex-m4f", "thumbv7em-none-eabihf", "Cortex-M4F, single-precision FPU (binary64 in software)", 168e6,
           "168 MHz (e.g. STM32F4)",
           ("qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
            "-chardev", "stdio,id=console", "-semihosting-config", "enable=on,target=native,chardev=console",
            "-kernel")),
    Target("cortex-m7", "thumbv7em-none-eabihf", "Cortex-M7, double-precision FPU (target-cpu=cortex-m7)", 480e6,
           "480 MHz (e.g. STM32H7)",
           ("qemu-system-arm", "-M", "mps2-an500", "-nographic", "-monitor", "none", "-serial", "none",
            "-chardev", "stdio,id=console", "-semihosting-config", "enable=on,target=native,chardev=console",
            "-kernel"), build_dir="cortex-m7"),
)
#: Cycles per instruction assumed for the times: 1, a single-issue in-order core with
#: single-cycle memory (a lower bound on the time; waits and taken branches raise it).
CPI = 1.0
REFERENCE_CLOCK_HZ = 100e6
#: The paper's estimate (Sec. IV-E): about 1,000 cycles of dedicated logic, < 10 us at 100 MHz.
PAPER_CYCLES = 1_000


def count_intervals(log: Iterable[str], begin: str, end: str) -> list[int]:
    """Guest instructions between each execution of the block at ``begin`` and the next at ``end``
    (8-digit hex PCs), from a log with ``in_asm`` blocks and ``exec`` trace lines."""
    sizes: dict[str, int] = {}
    block_pc: str | None = None
    block_size = 0
    running: int | None = None
    counts: list[int] = []
    for line in log:
        head = line[:1]
        if head == "T":  # Trace 0: 0x<host> [<cs_base>/<pc>/<flags>/<cflags>] symbol
            start = line.index("[") + 10
            pc = line[start:start + 8]
            if pc == begin:
                running = 0
            elif pc == end:
                if running is not None:
                    counts.append(running)
                running = None
            elif running is not None:
                running += sizes[pc]
        elif head == "0" and line[1:2] == "x":
            if block_pc is None:
                block_pc = line[2:10]
            block_size += 1
        elif head == "\n" and block_pc is not None:
            sizes[block_pc] = block_size
            block_pc, block_size = None, 0
        elif line.startswith("IN:"):
            block_pc, block_size = None, 0
    return counts


def run_counted(target: Target) -> tuple[list[str], list[int]]:
    """The harness's output lines and the instruction count of each of its intervals."""
    read_fd, write_fd = os.pipe()
    log_option = ["-d", "in_asm,exec,nochain", "-D", f"/dev/fd/{write_fd}"]
    if target.command[0] == "qemu-riscv32":
        command = [*target.command, *log_option, str(target.elf)]
    else:
        command = [*target.command[:-1], *log_option, target.command[-1], str(target.elf)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, pass_fds=(write_fd,))
    os.close(write_fd)
    output: list[str] = []
    reader = threading.Thread(target=lambda: output.extend(process.stdout or []))
    reader.start()
    marks: list[str] = []
    with os.fdopen(read_fd, "r", buffering=1 << 20) as log:
        # The marks' addresses are the harness's first line, printed before the first kernel call.
        deadline = time.monotonic() + 60
        while not marks and time.monotonic() < deadline:
            reader.join(0.05)
            marks = [line for line in output if line.startswith("marks ")]
        if not marks:
            process.kill()
            raise SystemExit(f"{target.name}: the harness printed no 'marks' line within 60 s; output: {output[:5]}")
        begin, end = (f"{int(value) & ~1:08x}" for value in marks[0].split()[1:3])
        counts = count_intervals(log, begin, end)
    status = process.wait()
    reader.join()
    if status != 0 or not any(line.startswith("result pass") for line in output):
        raise SystemExit(f"{target.name}: the harness failed (exit {status}): {[l for l in output if 'result' in l]}")
    return output, counts


def tabulate(output: list[str], counts: list[int]) -> dict[str, dict[str, list[int]]]:
    """{case: {stage: [instructions of each call]}} with the marks' own cost subtracted."""
    labels = [line.split()[1:3] for line in output if line.startswith("count ")]
    if len(labels) != len(counts):
        raise SystemExit(f"{len(labels)} named intervals but {len(counts)} counted in the trace")
    overhead = counts[labels.index(["marks", "empty"])]
    table: dict[str, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    for (case, stage), count in zip(labels, counts):
        table[case][stage].append(count - overhead)
    stacks: dict[str, int] = defaultdict(int)
    for line in output:
        if line.startswith("stack "):
            _, case, stage, size = line.split()
            stacks[stage] = max(stacks[stage], int(size))
    table["peak-stack-bytes"] = {stage: [size] for stage, size in stacks.items()}
    table["marks"]["overhead"] = [overhead]
    return table


def pilot_counts(output: list[str]) -> dict[str, int]:
    """M of each case, from the harness's ``pattern CASE selected_bytes=B s2=L m=M`` lines."""
    counts = {}
    for line in output:
        if line.startswith("pattern "):
            fields = dict(part.split("=", 1) for part in line.split()[2:])
            counts[line.split()[1]] = int(fields["m"])
    return counts


def summarise(target: Target, table: dict, pilots: dict[str, int]) -> list[dict]:
    rows = []
    for case, stages in table.items():
        if case in ("marks", "peak-stack-bytes"):
            continue
        m = pilots[case]
        if "refine_knn" in stages:
            fused = stages["refine_knn"][0]
            tau = stages["tau"][0]
            row = {"case": case, "M": m, "refine_knn": fused, "gradient": stages["gradient"][0], "tau": tau,
                   "draw": stages["select"][0] - tau, "expand": stages["expand"][0]}
            total = fused
        else:
            per_row = stages["row"]
            total = stages["stream-new"][0] + sum(per_row) + stages["finish"][0]
            nw = m // len(per_row)
            row = {"case": case, "M": m, "stream_total": total, "per_pilot_sample": total / m,
                   "worst_row_per_sample": max(per_row[1:] + stages["finish"]) / nw,
                   "median_row_per_sample": statistics.median(per_row[1:]) / nw}
        row.update({"per_pilot_pixel": total / m, "grid": stages["grid-rows"][0] + stages["grid-cols"][0],
                    "ms_at_100MHz": total * CPI / REFERENCE_CLOCK_HZ * 1e3,
                    "ms_at_typical_clock": total * CPI / target.clock_hz * 1e3})
        rows.append(row)
    return rows


def pilot_rate(ratio: float) -> dict[str, float]:
    """Seconds per incoming pilot sample in the timing model's streaming order on Art."""
    cli = shutil.which("sparsescan") or str(Path(sys.executable).with_name("sparsescan"))
    result = subprocess.run([cli, "timing", "art", "--sampler", "knn-streaming", "--ratio", str(ratio), "--order",
                             "streaming", "--json"], check=True, capture_output=True, text=True)
    report = json.loads(result.stdout)
    stages = [s for s in report["samplers"][0]["stages"] if s["name"] == "pilot"]
    per_sample = [s["t_scan_s"] / s["count"] for s in stages]
    return {"pilot_rows": len(stages), "median_s_per_pilot_sample": statistics.median(per_sample),
            "fastest_s_per_pilot_sample": min(per_sample)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write every figure to this file")
    parser.add_argument("--timing", action="store_true", help="add the timing model's pilot sample rate")
    parser.add_argument("--target", action="append", choices=[t.name for t in TARGETS], help="only these targets")
    args = parser.parse_args(argv)
    chosen = [t for t in TARGETS if not args.target or t.name in args.target]
    missing = [str(t.elf) for t in chosen if not t.elf.is_file()]
    if missing:
        print(f"skipped: no harness built at {', '.join(missing)}; run .ci/embedded.sh first", file=sys.stderr)
        return 0
    report: dict = {"cpi_assumed": CPI, "paper_cycles": PAPER_CYCLES, "targets": {}}
    for target in chosen:
        output, counts = run_counted(target)
        table = tabulate(output, counts)
        rows = summarise(target, table, pilot_counts(output))
        report["targets"][target.name] = {"cpu": target.cpu, "typical_clock": target.clock_note, "cases": rows,
                                          "peak_stack_bytes": {k: v[0] for k, v in table["peak-stack-bytes"].items()},
                                          "marks_overhead": table["marks"]["overhead"][0]}
        print(f"\n{target.name} ({target.cpu}); CPI {CPI:g} assumed; typical clock {target.clock_note}")
        print(f"{'case':28} {'M':>6} {'instructions':>13} {'/pilot px':>9} {'gradient':>9} {'tau':>9} {'draw':>9} "
              f"{'expand':>9} {'ms@100MHz':>9} {'ms@typ':>7}")
        for row in rows:
            total = row.get("refine_knn", row.get("stream_total"))
            stages = [row.get(k) for k in ("gradient", "tau", "draw", "expand")]
            cells = " ".join(f"{s:>9}" if s is not None else f"{'-':>9}" for s in stages)
            print(f"{row['case']:28} {row['M']:>6} {total:>13} {row['per_pilot_pixel']:>9.1f} {cells} "
                  f"{row['ms_at_100MHz']:>9.2f} {row['ms_at_typical_clock']:>7.2f}")
        stack = report["targets"][target.name]["peak_stack_bytes"]
        print("peak stack (bytes, the deepest call of each entry point): "
              + ", ".join(f"{k} {v}" for k, v in sorted(stack.items())))
    if args.timing:
        report["timing"] = {str(ratio): pilot_rate(ratio) for ratio in (0.1, 0.2)}
        for ratio, rate in report["timing"].items():
            print(f"timing model, knn-streaming on Art at xi = {ratio}: {rate['median_s_per_pilot_sample'] * 1e9:.0f} ns "
                  f"per pilot sample (median row; fastest {rate['fastest_s_per_pilot_sample'] * 1e9:.0f} ns)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
