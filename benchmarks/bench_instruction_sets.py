"""The kernel's computations under each instruction set the processor runs, side by side.

    .venv/bin/python benchmarks/bench_instruction_sets.py [--rounds N]

``sparsescan._native`` compiles the kernel's computations for x86-64-v3 (AVX2) and x86-64-v4
(AVX-512) besides the baseline and runs the widest the processor has
(native/python/src/isa.rs); every variant gives the same bits (tests/test_instruction_sets.py).
This times each binding under each set in one process, the sets interleaved round after round,
and prints medians and each set's ratio to the baseline:

- the refinement on the k-NN sampler's pilot of the 463x370 Middlebury Art map at xi = 0.2
  (from $SPARSESCAN_DATA; bench_sampling.py's synthetic stand-in, said so, without it): the
  gradient, the selection (its check, tau, the draw) and the whole ``refine_knn``;
- the reconstructors' cores on a 352x1216 plane (the KITTI depth-completion crop's size) of
  smooth synthetic depth with 5 % of its pixels sampled below the top 100 rows: the real-time
  morphological fill (Gaussian blur, near and far surfaces), the biharmonic fill, one L1-TV2
  iteration (L1-diag) and the visibility step.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sampling import SEED, art_scene, knn_pilot  # noqa: E402

from sparsescan.engine import native_available  # noqa: E402
from sparsescan.reconstruct.l1_tv2 import L1TV2Solver  # noqa: E402


def calls(native) -> tuple[dict, str]:
    scene, label = art_scene()
    rows, cols, _, x1, count, _ = knn_pilot(scene, 0.2)
    gradient = native.gradient_magnitude(x1).ravel()
    h, w = 352, 1216
    yy, xx = np.mgrid[0:h, 0:w]
    depth = 5.0 + 40.0 * yy / h + 3.0 * np.sin(xx / 37.0)
    known = np.random.default_rng(3).uniform(size=(h, w)) < 0.05
    known[:100] = False
    indices = np.flatnonzero(known)
    values = depth.ravel()[indices]
    sparse = np.full((h, w), np.nan)
    sparse.ravel()[indices] = values
    solver = L1TV2Solver((h, w), indices, values / values.max(), variant="L1-diag", engine="native")
    return {
        "gradient (Art pilot)": lambda: native.gradient_magnitude(x1),
        "select_representatives": lambda: native.select_representatives(gradient, count, seed=SEED),
        "refine_knn": lambda: native.refine_knn(x1, rows, cols, *scene.shape, count=count, seed=SEED),
        "morphological (352x1216)": lambda: native.morphological_fill(indices, values, (h, w), near_far=True),
        "biharmonic_fill": lambda: native.biharmonic_fill(indices, values / values.max(), (h, w)),
        "l1-tv2 iteration": solver.step,
        "hidden_returns": lambda: native.hidden_returns(sparse, reach=4, tolerance=0.1, tolerance_m=0.5),
    }, label


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30, help="rounds of every call under every set (default 30)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be at least 1")
    if not native_available():
        print("sparsescan._native is not built: nothing to time")
        return 0
    from sparsescan import _native

    sets = _native.instruction_sets()
    chosen = _native.instruction_set()
    work, label = calls(_native)
    times: dict[tuple[str, str], list[float]] = {(name, s): [] for name in work for s in sets}
    try:
        for _ in range(args.rounds):
            for s in sets:
                _native.use_instruction_set(s)
                for name, call in work.items():
                    start = time.perf_counter()
                    call()
                    times[(name, s)].append(time.perf_counter() - start)
    finally:
        _native.use_instruction_set(chosen)
    print(f"refinement on {label}; medians of {args.rounds} rounds, sets interleaved; ratio to the baseline")
    print(f"{'call':26s}" + "".join(f"{s:>24s}" for s in sets))
    for name in work:
        base = statistics.median(times[(name, "baseline")])
        cells = []
        for s in sets:
            median = statistics.median(times[(name, s)])
            cells.append(f"{median * 1e3:9.3f} ms ({median / base:4.2f}x)")
        print(f"{name:26s}" + "".join(f"{cell:>24s}" for cell in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
