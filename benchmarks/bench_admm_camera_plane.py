"""ADMM on a KITTI camera plane: the completion's setting against the toolbox's, and how far each
stops from the minimum (issue 21 item 3).

    python benchmarks/bench_admm_camera_plane.py [--data-dir DIR] [--frames 8,9] [--methods admm-wt,admm-wtct]
                                                 [--repeats 3] [--reference-iterations 3000,1500] [--json OUT]

For each frame of the shared raw drive (the input and semi-dense ground truth of
``bench_completion.py``, 1216 x 352) and each method, three runs on the same acquisition
(``completion.prepare_scan``, the visibility step on):

- ``camera plane``: the options the completion runs it with (``completion.CAMERA_PLANE_DEFAULTS``:
  the biharmonic warm start, 10x penalties, the iteration cap); time per frame as the median of
  ``--repeats`` runs, wall and CPU (``time.process_time``) side by side;
- ``toolbox``: the method's own defaults ([13]'s start, 400 iterations), one run;
- ``reference``: [13]'s start run for ``--reference-iterations`` iterations with no stopping rule,
  the objective taken as the minimum's stand-in.

It prints each run's objective, its gap to the reference (objective / reference - 1), and RMSE /
MAE (mm) of the finished map scored as the devkit scores it (``metrics.devkit_score``; the map
finished by ``completion.finish_scan``, as ``complete_depth`` does). One core (thread counts
pinned before numpy loads). ``--quick``: frame 8, one repeat, reference at 800 / 400 iterations.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from bench_completion import drive_frames  # noqa: E402
from sparsescan.completion import finish_scan, prepare_scan, sparse_depth_scene  # noqa: E402
from sparsescan.data.registry import resolve_data_dir  # noqa: E402
from sparsescan.metrics import devkit_score  # noqa: E402
from sparsescan.reconstruct import reconstruct  # noqa: E402

METHODS = ("admm-wt", "admm-wtct")
REFERENCE_ITERATIONS = {"admm-wt": 3000, "admm-wtct": 1500}


def timed(acquisition, method, options):
    """(depth, info, wall s, CPU s) of one run."""
    wall, cpu = time.perf_counter(), time.process_time()
    depth, info = reconstruct(acquisition, method=method, **options)
    return depth, info, time.perf_counter() - wall, time.process_time() - cpu


def scored(depth, scan, truth):
    score = devkit_score(scan.scene.to_original(finish_scan(depth, scan)), truth)
    return score["rmse_mm"], score["mae_mm"]


def frame_rows(frame, sparse, truth, methods, repeats, reference_iterations):
    scan = prepare_scan(sparse_depth_scene(sparse))
    rows = []
    for method in methods:
        reconstruct(scan.acquisition, method=method, max_iterations=1)  # builds the cached transforms
        setting = scan.options_for(method, {})
        runs = [timed(scan.acquisition, method, setting) for _ in range(repeats)]
        depth, info = runs[-1][:2]
        camera = {"iterations": info.iterations, "objective": info.objective,
                  "wall_s": float(np.median([r[2] for r in runs])), "cpu_s": float(np.median([r[3] for r in runs]))}
        toolbox_depth, toolbox, wall, cpu = timed(scan.acquisition, method, {})
        reference_depth, reference, _, _ = timed(scan.acquisition, method,
                                                 {"max_iterations": reference_iterations[method], "tol": 1e-12})
        best = min(reference.objective, min(h["objective"] for h in reference.history))
        row = {"frame": frame, "method": method, "reference_iterations": reference.iterations,
               "reference_objective": best}
        for name, run, run_depth in (("camera_plane", camera, depth),
                                     ("toolbox", {"iterations": toolbox.iterations, "objective": toolbox.objective,
                                                  "wall_s": wall, "cpu_s": cpu}, toolbox_depth),
                                     ("reference", {"iterations": reference.iterations,
                                                    "objective": reference.objective}, reference_depth)):
            rmse, mae = scored(run_depth, scan, truth)
            row[name] = {**run, "gap": run["objective"] / best - 1.0, "rmse_mm": rmse, "mae_mm": mae}
        rows.append(row)
    return rows


def print_rows(rows):
    print("| frame | method | run | iterations | objective | gap to reference | RMSE mm | MAE mm | wall ms | CPU ms |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in rows:
        for name in ("camera_plane", "toolbox", "reference"):
            run = row[name]
            times = (f"{1000 * run['wall_s']:.0f} | {1000 * run['cpu_s']:.0f}" if "wall_s" in run else "- | -")
            print(f"| {row['frame']} | {row['method']} | {name.replace('_', ' ')} | {run['iterations']} | "
                  f"{run['objective']:.4f} | {100 * run['gap']:+.1f} % | {run['rmse_mm']:.0f} | {run['mae_mm']:.0f} | "
                  f"{times} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--data-dir", default=None)
    parser.add_argument("--frames", default=None, help="Drive frames, comma-separated (default 8,9).")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--repeats", type=int, default=None, help="Runs of the camera-plane setting (default 3).")
    parser.add_argument("--reference-iterations", default=None,
                        help="Iterations of the reference run per method, comma-separated (default 3000,1500).")
    parser.add_argument("--json", default=None, help="Also write the rows as JSON to this file.")
    args = parser.parse_args(argv)
    methods = tuple(args.methods.split(","))
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        parser.error(f"--methods takes {', '.join(METHODS)}; got {', '.join(unknown)}")
    frames = tuple(int(v) for v in args.frames.split(",")) if args.frames else ((8,) if args.quick else (8, 9))
    repeats = args.repeats or (1 if args.quick else 3)
    reference = dict(REFERENCE_ITERATIONS) if not args.quick else {"admm-wt": 800, "admm-wtct": 400}
    if args.reference_iterations:
        counts = [int(v) for v in args.reference_iterations.split(",")]
        if len(counts) != len(methods) or min(counts) < 1:
            parser.error("--reference-iterations takes one positive count per method")
        reference = dict(zip(methods, counts))
    start = time.perf_counter()
    rows = []
    for frame, sparse, truth in drive_frames(resolve_data_dir(args.data_dir), frames):
        rows.extend(frame_rows(frame, sparse, truth, methods, repeats, reference))
    print(f"KITTI raw drive 0009, frames {','.join(map(str, frames))}: 1216 x 352, one core; the gap is to the "
          "lowest objective of the reference run")
    print_rows(rows)
    print(f"\n{time.perf_counter() - start:.0f} s in all")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
