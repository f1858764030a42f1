"""Each refinement stage of the Rust kernel on the Art pilot (docs/kernel.md, "Host speed").

    .venv/bin/python benchmarks/bench_kernel_stages.py [--repeat N] [--ratio XI] [--kernel DIR]

Writes the k-NN sampler's pilot of the 463x370 Middlebury Art map at xi (default 0.2; alpha 0.5,
from $SPARSESCAN_DATA, or bench_sampling.py's synthetic stand-in, said so) to a temporary folder and
runs the kernel crate's ``bench_stages`` example on it (``cargo run --release --features std``):
medians of N calls of the gradient, tau, the draw, the expansion and the whole ``refine_knn``.
``--kernel`` names another tree's ``native`` folder (a "before" to run in turn with this one).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sampling import art_scene, knn_pilot  # noqa: E402


NATIVE = Path(__file__).resolve().parent.parent / "native"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=501, help="calls per stage (default 501)")
    parser.add_argument("--ratio", type=float, default=0.2, help="the budget xi (default 0.2)")
    parser.add_argument("--kernel", type=Path, default=NATIVE, help="the native folder to build (default this tree's)")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if shutil.which("cargo") is None:
        print("cargo is not on PATH: nothing to time")
        return 0
    scene, label = art_scene()
    rows, cols, _, x1, count, _ = knn_pilot(scene, args.ratio)
    print(f"scene: {label}; xi = {args.ratio}; pilot {rows.size}x{cols.size}, K = {count}; kernel {args.kernel}")
    with tempfile.TemporaryDirectory() as folder:
        files = [Path(folder) / name for name in ("x1.f64", "rows.u32", "cols.u32")]
        x1.astype("<f8").tofile(files[0])
        rows.astype("<u4").tofile(files[1])
        cols.astype("<u4").tofile(files[2])
        command = ["cargo", "run", "-q", "--release", "--features", "std", "--example", "bench_stages",
                   "-p", "sparsescan-kernel", "--", *map(str, files), str(scene.shape[0]), str(scene.shape[1]),
                   str(count), "--repeat", str(args.repeat)]
        return subprocess.call(command, cwd=args.kernel)


if __name__ == "__main__":
    sys.exit(main())
