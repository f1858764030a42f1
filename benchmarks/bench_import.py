"""How long `import sparsescan`, `sparsescan --version` and `sparsescan --help` take in a fresh
interpreter (issue 19's light import: target under 0.3 s), median of ``--runs`` processes, with
the bare interpreter's start beside them for the ratio.

    python benchmarks/bench_import.py [--runs 15]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

CASES = {
    "python -c pass (interpreter start)": "pass",
    "import sparsescan": "import sparsescan",
    "sparsescan --version": "import sys; sys.argv = ['sparsescan', '--version']\nfrom sparsescan.cli import main\nmain()",
    "sparsescan --help": "import sys; sys.argv = ['sparsescan', '--help']\nfrom sparsescan.cli import main\nmain()",
    "sparsescan run --help (loads the registries)":
        "import sys; sys.argv = ['sparsescan', 'run', '--help']\nfrom sparsescan.cli import main\nmain()",
}


def _seconds(code: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15, help="processes per case (default 15)")
    args = parser.parse_args(argv)
    if not 1 <= args.runs <= 1000:
        parser.error("--runs must be in [1, 1000]")
    timings = {name: [] for name in CASES}
    for _ in range(args.runs):  # interleaved, so that a burst of load hits every case alike
        for name, code in CASES.items():
            timings[name].append(_seconds(code))
    base = statistics.median(timings["python -c pass (interpreter start)"])
    print(f"{'case':<48} {'median s':>9} {'min s':>7} {'x start':>8}")
    for name, values in timings.items():
        median = statistics.median(values)
        print(f"{name:<48} {median:9.3f} {min(values):7.3f} {median / base:8.1f}")


if __name__ == "__main__":
    main()
