"""Reconstruction benchmark: median time and PSNR of every reconstructor, side by side.

    python benchmarks/bench_reconstruct.py [--quick] [--data-dir DIR] [--repeats N] [--json OUT]

Conditions: the 463x370 Middlebury 2005 images Art and Moebius, sampled at 10 % and 20 % by the
k-NN sampler (4-NN square, alpha = 0.5) and the uniform grid, seed 0. For each condition and each
reconstructor it reports the median wall time and CPU time over ``--repeats`` runs (every run
cold: the triangulation cache is cleared first; a run over 5 CPU seconds is not repeated), the PSNR on [0, 1] over the valid pixels, the
iterations and the objective. For L1-TV2 it also solves each problem to convergence (tol 1e-9,
``--reference-iterations``) and reports the PSNR gap of the default run to that converged PSNR,
and the objective's relative gap. It ends with where the time goes (cProfile of one run of each
iterative method, the top functions by own time).

It runs on one core: the BLAS/FFT thread counts are pinned to 1 before numpy is imported. CPU
time is reported beside wall time because the machine may be shared; the targets are judged on
CPU time when the two differ.

``--quick``: Art only, 10 % and 20 % k-NN, one repeat, a shorter reference solve.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from sparsescan.data import load_scene  # noqa: E402
from sparsescan.metrics import psnr  # noqa: E402
from sparsescan.reconstruct import METHODS, reconstruct  # noqa: E402
from sparsescan.reconstruct.interpolate import clear_pattern_cache  # noqa: E402
from sparsescan.sampling import sample  # noqa: E402

SCENES = ("middlebury/2005/Art", "middlebury/2005/Moebius")
RATIOS = (0.1, 0.2)
SAMPLERS = ("knn", "grid")
#: admm-wtct is also run at a fixed 100 iterations, the budget of the speed target.
EXTRA_RUNS = {"admm-wtct@100": ("admm-wtct", {"max_iterations": 100})}
L1_METHODS = ("l1-tv2", "l1-tv2-diag")
#: A method whose run takes longer than this (CPU seconds) is not repeated.
SLOW_RUN_S = 5.0


def timed(acq, method, options):
    clear_pattern_cache()
    wall0, cpu0 = time.perf_counter(), time.process_time()
    depth, info = reconstruct(acq, method=method, **options)
    return depth, info, time.perf_counter() - wall0, time.process_time() - cpu0


def bench_condition(scene, sampler, ratio, methods, repeats, reference_iterations):
    acq = sample(scene, sampler, ratio=ratio, rng=0)
    rows = []
    for label, (method, options) in methods.items():
        walls, cpus = [], []
        for _ in range(repeats):
            depth, info, wall, cpu = timed(acq, method, options)
            walls.append(wall)
            cpus.append(cpu)
            if cpu > SLOW_RUN_S:  # the spread of a run this long is small next to its length
                break
        row = {"scene": scene.name.split("/")[-1], "sampler": sampler, "ratio": ratio, "samples": acq.samples,
               "method": label, "runs": len(walls), "wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus),
               "psnr_db": psnr(depth, scene.depth, mask=scene.valid), "iterations": info.iterations,
               "objective": info.objective, "converged": info.converged}
        if method in L1_METHODS and reference_iterations:
            ref, ref_info, _, _ = timed(acq, method, {"tol": 1e-9, "max_iterations": reference_iterations})
            row["reference_psnr_db"] = psnr(ref, scene.depth, mask=scene.valid)
            row["reference_objective"] = ref_info.objective
            row["psnr_gap_db"] = row["psnr_db"] - row["reference_psnr_db"]
            row["objective_gap"] = info.objective / ref_info.objective - 1.0
        rows.append(row)
        print(format_row(row), flush=True)
    return rows


HEADER = (f"{'scene':<8} {'sampler':<7} {'xi':>4} {'method':<14} {'wall s':>7} {'cpu s':>7} {'PSNR dB':>8} "
          f"{'iters':>6} {'objective':>11} {'conv PSNR':>9} {'gap dB':>7} {'obj gap':>8}")


def format_row(row):
    objective = "" if row["objective"] is None else f"{row['objective']:.6g}"
    text = (f"{row['scene']:<8} {row['sampler']:<7} {row['ratio']:>4.2f} {row['method']:<14} {row['wall_s']:>7.3f} "
            f"{row['cpu_s']:>7.3f} {row['psnr_db']:>8.3f} {row['iterations']:>6d} {objective:>11}")
    if "reference_psnr_db" in row:
        text += f" {row['reference_psnr_db']:>9.3f} {row['psnr_gap_db']:>+7.3f} {100 * row['objective_gap']:>7.2f}%"
    return text


def summarise(rows, labels):
    print("\nSummary over all conditions (median wall / CPU time; mean PSNR; time ratio to 'linear'):")
    print(f"{'method':<14} {'wall s':>7} {'cpu s':>7} {'x linear':>8} {'PSNR dB':>8} {'max |gap| dB':>12}")
    linear_cpu = statistics.median(r["cpu_s"] for r in rows if r["method"] == "linear") if "linear" in labels else None
    for label in labels:
        mine = [r for r in rows if r["method"] == label]
        if not mine:
            continue
        cpu = statistics.median(r["cpu_s"] for r in mine)
        ratio = f"{cpu / linear_cpu:>8.2f}" if linear_cpu else f"{'':>8}"
        gaps = [abs(r["psnr_gap_db"]) for r in mine if "psnr_gap_db" in r]
        gap = f"{max(gaps):>12.3f}" if gaps else f"{'':>12}"
        print(f"{label:<14} {statistics.median(r['wall_s'] for r in mine):>7.3f} {cpu:>7.3f} {ratio} "
              f"{statistics.mean(r['psnr_db'] for r in mine):>8.3f} {gap}")


def where_the_time_goes(scene, methods, top):
    """cProfile of one run of each iterative method on the first condition."""
    acq = sample(scene, "knn", ratio=0.1, rng=0)
    print(f"\nWhere the time goes ({scene.name.split('/')[-1]}, knn, 10 %; cProfile, top {top} by own time):")
    for label, (method, options) in methods.items():
        if method in ("nearest", "linear", "cubic") and label != "cubic":
            continue
        clear_pattern_cache()
        profiler = cProfile.Profile()
        profiler.enable()
        _, info = reconstruct(acq, method=method, **options)
        profiler.disable()
        stream = io.StringIO()
        stats = pstats.Stats(profiler, stream=stream)
        total = sum(v[2] for v in stats.stats.values())
        ranked = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:top]
        parts = ", ".join(f"{_short(func)} {100 * v[2] / total:.0f}%" for func, v in ranked)
        per_iteration = ""
        if info.iterations > 1:
            setup = info.options.get("setup_s")
            loop = info.wall_s - (setup or 0.0)
            per_iteration = f"; {1e3 * loop / info.iterations:.2f} ms/iteration"
            if setup is not None:
                per_iteration += f", warm start + setup {setup:.3f} s"
        print(f"  {label:<14} ({info.wall_s:.2f} s under the profiler{per_iteration}): {parts}")


def _short(func):
    filename, line, name = func
    module = os.path.basename(filename).replace(".py", "")
    return f"{module}.{name}" if module and not module.startswith("{") else name


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="Art at 10 %% and 20 %% k-NN, one repeat.")
    parser.add_argument("--data-dir", default=os.environ.get("SPARSESCAN_DATA"),
                        help="Middlebury data directory (default: $SPARSESCAN_DATA).")
    parser.add_argument("--repeats", type=int, default=None, help="Runs per cell (default 3; 1 with --quick).")
    parser.add_argument("--reference-iterations", type=int, default=None,
                        help="Iterations of the converged L1-TV2 reference (default 10000; 3000 with --quick; "
                             "0 to skip).")
    parser.add_argument("--methods", default=",".join([*METHODS, *EXTRA_RUNS]),
                        help="Comma-separated reconstructors.")
    parser.add_argument("--json", dest="json_out", default=None, help="Also write the rows to this JSON file.")
    args = parser.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    reference_iterations = args.reference_iterations
    if reference_iterations is None:
        reference_iterations = 3000 if args.quick else 10000
    labels = [m.strip() for m in args.methods.split(",") if m.strip()]
    methods = {}
    for label in labels:
        if label in EXTRA_RUNS:
            methods[label] = EXTRA_RUNS[label]
        elif label in METHODS:
            methods[label] = (label, {})
        else:
            parser.error(f"unknown method {label!r}; choose from {', '.join([*METHODS, *EXTRA_RUNS])}")
    scenes = SCENES[:1] if args.quick else SCENES
    samplers = SAMPLERS[:1] if args.quick else SAMPLERS
    print(f"sparsescan reconstruction benchmark: {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}, one thread; "
          f"{repeats} repeat(s), medians")
    print(HEADER)
    rows = []
    for name in scenes:
        try:
            scene = load_scene(name, data_dir=args.data_dir)
        except (FileNotFoundError, ValueError, OSError) as exc:
            sys.exit(f"cannot load {name}: {exc} (set SPARSESCAN_DATA or pass --data-dir)")
        for sampler in samplers:
            for ratio in RATIOS:
                rows.extend(bench_condition(scene, sampler, ratio, methods, repeats, reference_iterations))
    summarise(rows, labels)
    where_the_time_goes(load_scene(scenes[0], data_dir=args.data_dir), methods, top=5)
    if args.json_out:
        with open(args.json_out, "w") as handle:
            json.dump(rows, handle, indent=1)


if __name__ == "__main__":
    main()
