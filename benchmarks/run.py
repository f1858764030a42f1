"""Run every benchmark in one go: `make bench` (or `python benchmarks/run.py [--quick] [--only NAME]`).

Each benchmark prints its own table with the compared variants side by side (native vs numpy
kernels, reconstructors against each other, quantisation depths), as medians over repeats and
ratios, because this machine is shared and noisy: absolute times vary, ratios from one run hold.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: name -> (script, arguments for --quick, arguments for a full run)
BENCHMARKS = {
    "native": ("bench_native.py", ["--quick"], []),
    "sampling": ("bench_sampling.py", ["--quick"], []),
    "kernel_stages": ("bench_kernel_stages.py", ["--repeat", "101"], []),
    "instruction_sets": ("bench_instruction_sets.py", ["--rounds", "10"], []),
    "no_returns": ("bench_no_returns.py", ["--quick"], []),
    "contourlet": ("bench_contourlet.py", ["--repeats", "5"], []),
    "reconstruct": ("bench_reconstruct.py", ["--quick"], []),
    "container": ("bench_container.py", ["--fuzz-seconds", "5", "--fuzz-iterations", "3000"], []),
    "realtime": ("bench_realtime.py", ["--quick"], []),
    "pipeline": ("bench_pipeline.py", ["--quick"], []),
    "kitti": ("bench_kitti.py", ["--quick"], []),
    "sequences": ("bench_sequences.py", ["--quick"], ["--ablation", "--streaming-tau"]),
    "completion": ("bench_completion.py", ["--quick"], []),
    "admm_camera_plane": ("bench_admm_camera_plane.py", ["--quick"], []),
    "import": ("bench_import.py", ["--runs", "5"], []),
    "memory": ("bench_memory.py", ["--sizes", "128", "384"], []),
    # Instruction counts under QEMU of what .ci/embedded.sh built (skipped, saying so, without it).
    "embedded": ("bench_embedded.py", ["--target", "riscv32imc"], ["--timing"]),
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="Fewer repeats and cases (a few minutes in all).")
    parser.add_argument("--only", action="append", choices=sorted(BENCHMARKS), help="Run only these (repeatable).")
    args = parser.parse_args(argv)
    env = dict(os.environ)
    env.setdefault("SPARSESCAN_DATA", str(HERE.parent.parent / "shared" / "data"))
    failures = []
    for name in args.only or BENCHMARKS:
        script, quick, full = BENCHMARKS[name]
        command = [sys.executable, str(HERE / script), *(quick if args.quick else full)]
        print(f"\n=== {name}: {' '.join(command[1:])}", flush=True)
        start = time.perf_counter()
        code = subprocess.call(command, env=env)
        print(f"=== {name}: exit {code} after {time.perf_counter() - start:.1f} s", flush=True)
        if code:
            failures.append(name)
    if failures:
        print(f"failed: {', '.join(failures)}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
