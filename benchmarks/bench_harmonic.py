"""Harmonic hole fill benchmark: ``biharmonic(acq)`` on oracle patterns, native kernel against numpy.

    python benchmarks/bench_harmonic.py [--data-dir DIR] [--repeat N] [--starts]

Conditions: Middlebury Art, Monopoly (2006) and Moebius, the oracle sampler (samples crowded on
depth edges, large unmeasured regions, so ``holes="auto"`` picks the harmonic fill) at xi = 0.1
and 0.2, seed 0. For each, ``biharmonic`` with ``engine="native"`` (the Rust multigrid CG of
native/kernel/src/multigrid.rs, started from the mean of the samples) and ``engine="numpy"`` (the
reference, reconstruct/multigrid.py, started from the cascade's first-order fill): the median
CPU time of ``--repeat`` runs after a warm-up run (one core: BLAS threads pinned to 1), the CG steps, the PSNR
(``metrics.score``) and the largest difference between the two maps.

``--starts``: instead, the native solve from the mean of the samples against the same solve from
the cascade's first-order fill (``biharmonic_fill(..., order=1)`` in numpy, its time included),
the choice documented in ``biharmonic._harmonic_fill``.

``--over-correction``: instead, the CG steps of the numpy reference to a relative residual of
1e-8 on one hole as wide as the image (the top and bottom rows sampled), 32 to 256 pixels, with
the coarse correction unscaled and scaled by ``multigrid.OVER_CORRECTION``: the figures of that
constant's comment.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sparsescan.data import load_scene  # noqa: E402
from sparsescan.metrics import score  # noqa: E402
from sparsescan.reconstruct.biharmonic import (DEFAULT_ITERATIONS, HOLE_MAX_STEPS, HOLE_TOLERANCE,  # noqa: E402
                                               biharmonic, biharmonic_fill)
from sparsescan.sampling import sample  # noqa: E402

SCENES = ("middlebury/2005/Art", "middlebury/2006/Monopoly", "middlebury/2005/Moebius")
RATIOS = (0.1, 0.2)
ENGINES = ("native", "numpy")


def timed(acquisition, engine, repeat):
    """(median CPU seconds, map, info) of ``repeat`` runs of ``biharmonic``, after one untimed run:
    a process's first fill also pays for its first touch of the working memory (~16 MB at
    463 x 370; page faults cost ~10 ms on the measuring VM), which a frame loop pays once."""
    biharmonic(acquisition, engine=engine)
    times = []
    for _ in range(repeat):
        start = time.process_time()
        dense, info = biharmonic(acquisition, engine=engine)
        times.append(time.process_time() - start)
    return statistics.median(times), dense, info


def compare_starts(scene, acquisition, repeat):
    """The native solve from the mean against the same from the cascade's fill: one printed row."""
    from sparsescan._native import harmonic_fill
    keep = np.isfinite(acquisition.values)
    indices, values, shape = acquisition.indices[keep], acquisition.values[keep], acquisition.shape

    def from_mean():
        return harmonic_fill(indices, values, shape, tolerance=HOLE_TOLERANCE, max_iterations=HOLE_MAX_STEPS)

    def from_cascade():
        first, _ = biharmonic_fill(shape, indices, values, iterations=DEFAULT_ITERATIONS, order=1)
        return harmonic_fill(indices, values, shape, start=first, tolerance=HOLE_TOLERANCE,
                             max_iterations=HOLE_MAX_STEPS)

    row = []
    for solve in (from_mean, from_cascade):
        solve()
        times = []
        for _ in range(repeat):
            start = time.process_time()
            dense, steps, _ = solve()
            times.append(time.process_time() - start)
        row += [statistics.median(times) * 1e3, steps, score(dense, scene)["psnr_db"]]
    return row


def over_correction_steps() -> None:
    """The ablation of ``multigrid.OVER_CORRECTION``: printed rows of CG steps by hole width."""
    from sparsescan.reconstruct import multigrid

    chosen = multigrid.OVER_CORRECTION
    widths = (32, 64, 128, 256)
    print("multigrid CG steps to 1e-8 on a hole as wide as the image; numpy reference")
    print(f"{'scale':>6} " + " ".join(f"{width:>5}" for width in widths))
    try:
        for scale in (1.0, chosen):
            multigrid.OVER_CORRECTION = scale
            steps = []
            for side in widths:
                constrained = np.zeros((side, side), dtype=bool)
                constrained[0, :] = constrained[-1, :] = True
                values = np.where(constrained, np.linspace(0, 1, side)[None, :], 0.0)
                steps.append(multigrid.harmonic_fill(values, constrained, tolerance=1e-8)[1])
            print(f"{scale:>6.2f} " + " ".join(f"{count:>5}" for count in steps), flush=True)
    finally:
        multigrid.OVER_CORRECTION = chosen


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", default=os.environ.get("SPARSESCAN_DATA"),
                        help="Middlebury data directory (default: $SPARSESCAN_DATA).")
    parser.add_argument("--repeat", type=int, default=3, help="Runs per cell; the median is printed (default 3).")
    parser.add_argument("--starts", action="store_true",
                        help="Compare the native solve's starts (the mean, the cascade's fill) instead.")
    parser.add_argument("--over-correction", action="store_true",
                        help="Print the CG steps by hole width with the coarse correction unscaled and scaled instead.")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if args.over_correction:
        over_correction_steps()
        return
    if args.starts:
        print(f"native harmonic solve by its start; oracle sampler, seed 0; CPU ms, median of {args.repeat}")
        print(f"{'scene':<9} {'xi':>4} {'mean ms':>8} {'steps':>5} {'PSNR dB':>8} {'cascade ms':>10} {'steps':>5} "
              f"{'PSNR dB':>8}")
        for name in SCENES:
            scene = load_scene(name, data_dir=args.data_dir)
            for ratio in RATIOS:
                cells = compare_starts(scene, sample(scene, "oracle", ratio=ratio, rng=0), args.repeat)
                print(f"{name.split('/')[-1]:<9} {ratio:>4} {cells[0]:>8.1f} {cells[1]:>5} {cells[2]:>8.3f} "
                      f"{cells[3]:>10.1f} {cells[4]:>5} {cells[5]:>8.3f}", flush=True)
        return
    print(f"harmonic fill: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}, one thread; oracle sampler, seed 0; CPU ms, median of {args.repeat}")
    print(f"{'scene':<9} {'xi':>4} {'native ms':>9} {'steps':>5} {'PSNR dB':>8} {'numpy ms':>9} {'steps':>5} "
          f"{'PSNR dB':>8} {'speed-up':>8} {'max diff':>9}")
    for name in SCENES:
        try:
            scene = load_scene(name, data_dir=args.data_dir)
        except (FileNotFoundError, ValueError, OSError) as exc:
            sys.exit(f"cannot load {name}: {exc} (set SPARSESCAN_DATA or pass --data-dir)")
        for ratio in RATIOS:
            acquisition = sample(scene, "oracle", ratio=ratio, rng=0)
            cells = {engine: timed(acquisition, engine, args.repeat) for engine in ENGINES}
            for engine, (_, _, info) in cells.items():
                if info.options["fill"] != "harmonic" or info.options["engine"] != engine:
                    sys.exit(f"{name} xi={ratio}: expected the harmonic fill by {engine}; got {info.options}")
            (native_s, native_map, native_info), (numpy_s, numpy_map, numpy_info) = cells["native"], cells["numpy"]
            print(f"{name.split('/')[-1]:<9} {ratio:>4} {native_s * 1e3:>9.1f} "
                  f"{native_info.options['multigrid_steps']:>5} "
                  f"{score(native_map, scene)['psnr_db']:>8.3f} {numpy_s * 1e3:>9.1f} "
                  f"{numpy_info.options['multigrid_steps']:>5} {score(numpy_map, scene)['psnr_db']:>8.3f} "
                  f"{numpy_s / native_s:>7.1f}x {np.abs(native_map - numpy_map).max():>9.1e}", flush=True)


if __name__ == "__main__":
    main()
