"""Depth completion on the KITTI protocol: every camera-plane method beside Ku et al.'s baseline.

    python benchmarks/bench_completion.py [--quick] [--data-dir DIR] [--frames 5,6,...] [--methods a,b]
                                          [--repeats N] [--l1-iterations N] [--json OUT] [--iteration]
                                          [--visibility]

1. **The shared raw drive** (kitti/raw 2011_09_26_drive_0009, frames 5-14: those with five sweeps
   on each side): the sparse input is the frame's own sweep projected into image_02, the
   ground truth the semi-dense map of :mod:`sparsescan.data.semi_dense_truth` (11 sweeps,
   occluded and unsupported points removed); both cropped to the benchmark's 1216 x 352. Each
   method completes the input (``sparsescan.completion.complete_depth``), the result is
   written and read back as a KITTI depth PNG, and scored as the devkit scores it
   (``metrics.devkit_score``; mean per image): RMSE, MAE (mm), iRMSE, iMAE (1/km), delta1,
   the time per frame (the reconstructor's wall time: median over frames of the median of
   ``--repeats`` runs), the wall time of the whole call (``whole ms``, the same medians of
   ``time.perf_counter`` around ``complete_depth``: what a user's call takes, the scan's
   preparation (its visibility step) and finish included), the CPU time of the whole completion (``cpu ms``, the same medians of
   ``time.process_time`` around the call: the scan's preparation and finish as well, so at least
   the reconstructor's; on this shared machine it is the figure the load leaves alone) and the
   reconstructor's iterations (median over frames).
2. **The same table in regions** (ground-truth pixels of each image, pooled over the frames):
   ``top`` (above each column's topmost input return), ``far`` (truth beyond 40 m), ``edges``
   (the truth spans more than max(1 m, 10 %) in the pixel's 5 x 5 neighbourhood), ``rest``;
   with each region's share of the pixels and of each method's squared error.
3. **The shared object frame** (kitti/000000/camera, 1224 x 370): 20 % of the returns held
   out (seed 0), scored on them (``completion.complete_heldout``; ``whole ms`` is that whole call,
   the held-out draw and the scoring included).

4. **One L1-TV2 iteration** (``--iteration``, alone): the primal-dual step of ``l1-tv2`` and
   ``l1-tv2-diag`` at 1216 x 352 on frame 8's scan (from its biharmonic start), in the Rust
   kernel and in numpy, the median over ``--repeats`` x 50 steps after 20 warm-up steps, with
   their ratio.

5. **The visibility step alone** (``--visibility``, alone): ``visibility.hidden_returns`` on each
   drive frame's sparse input, in the Rust kernel and in numpy, the median over ``--repeats`` x
   10 calls, their ratio, and whether the two masks are the same.

One core (thread counts pinned before numpy loads). ``--quick``: frames 8-10, one repeat,
l1-tv2 and l1-tv2-diag capped at 100 iterations. Ratios to the baseline are printed in the same table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import ast  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy import ndimage  # noqa: E402

from sparsescan.completion import complete_depth, complete_heldout  # noqa: E402
from sparsescan.data import load_scene  # noqa: E402
from sparsescan.data.kitti_depth_png import read_depth_png_m, write_depth_png  # noqa: E402
from sparsescan.data.kitti_raw import KittiRawDrive  # noqa: E402
from sparsescan.data.registry import resolve_data_dir  # noqa: E402
from sparsescan.data.semi_dense_truth import kitti_crop, semi_dense_frame  # noqa: E402
from sparsescan.metrics import devkit_fill, devkit_score, mean_per_image  # noqa: E402
from sparsescan.reconstruct.interpolate import clear_pattern_cache  # noqa: E402

BASELINE = "morphological"
#: A method is NAME[:OPTION=VALUE[+...]][/raw]; /raw turns the real-scan steps off (no visibility
#: step, the method's own extrapolation above the top).
METHODS = ("morphological", "morphological:blur=gaussian", "morphological:blur=gaussian+surfaces=near-far",
           "biharmonic", "linear", "cubic", "nearest", "l1-tv2", "l1-tv2-diag", "admm-wt", "admm-wtct", "morphological/raw",
           "biharmonic/raw",
           "linear/raw", "l1-tv2/raw", "l1-tv2-diag/raw")
DRIVE = Path("kitti/raw/2011_09_26/2011_09_26_drive_0009_sync")
FRAMES = tuple(range(5, 15))
QUICK_FRAMES = (8, 9, 10)
FAR_M = 40.0
REGIONS = ("top", "far", "edges", "rest")
KEYS = ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "delta1")


def _option_value(text):
    """A number where the text is one (``tol=2e-4``), else the text (``blur=gaussian``)."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_method(spec, l1_iterations):
    """(reconstructor, its options, the completion's options) of a method spec (see METHODS)."""
    spec, raw = (spec[:-4], True) if spec.endswith("/raw") else (spec, False)
    name, _, text = spec.partition(":")
    options = {key: _option_value(value) for key, value in
               (item.split("=", 1) for item in filter(None, text.split("+")))}
    if name in ("l1-tv2", "l1-tv2-diag") and l1_iterations:
        options["max_iterations"] = l1_iterations
    steps = {"visibility": False, "above_top": "method"} if raw else {}
    return name, options, steps


def regions(sparse_m, truth_m):
    """Boolean maps of the regions (module notes) over the ground-truth pixels."""
    scored = np.isfinite(truth_m)
    has_input = np.isfinite(sparse_m)
    top_row = np.where(has_input.any(axis=0), np.argmax(has_input, axis=0), sparse_m.shape[0])
    top = scored & (np.arange(sparse_m.shape[0])[:, None] < top_row[None, :])
    far = scored & (truth_m > FAR_M)
    high = ndimage.maximum_filter(np.where(scored, truth_m, -np.inf), size=5)
    low = ndimage.minimum_filter(np.where(scored, truth_m, np.inf), size=5)
    edges = scored & (high - low > np.maximum(1.0, 0.1 * np.where(scored, truth_m, 0.0)))
    rest = scored & ~(top | far | edges)
    return {"top": top, "far": far, "edges": edges, "rest": rest}


def drive_frames(data_dir, frames):
    drive = KittiRawDrive(Path(data_dir) / DRIVE)
    for frame in frames:
        semi = semi_dense_frame(drive, frame)
        yield frame, kitti_crop(semi.sparse_m), kitti_crop(semi.truth_m)


def timed_runs(complete, reconstruct_s, method, repeats, l1_iterations):
    """``complete(name, options, steps)`` run ``repeats`` times for ``method``: the last result and the
    medians, in seconds, of the reconstructor's wall time (``reconstruct_s(result)``), of the whole
    call's wall time and of its CPU time."""
    walls, wholes, cpus = [], [], []
    for _ in range(repeats):
        clear_pattern_cache()
        name, options, steps = parse_method(method, l1_iterations)
        began, began_wall = time.process_time(), time.perf_counter()
        result = complete(name, options, steps)
        wholes.append(time.perf_counter() - began_wall)
        cpus.append(time.process_time() - began)
        walls.append(reconstruct_s(result))
    return result, float(np.median(walls)), float(np.median(wholes)), float(np.median(cpus))


def drive_rows(data_dir, frames, methods, repeats, l1_iterations):
    per_image = {method: [] for method in methods}
    times = {method: [] for method in methods}
    cpu_times = {method: [] for method in methods}
    whole_times = {method: [] for method in methods}
    iterations = {method: [] for method in methods}
    errors = {method: {region: [] for region in REGIONS} for method in methods}
    inverse = {method: {region: [] for region in REGIONS} for method in methods}
    squared = {method: 0.0 for method in methods}
    counts = {region: 0 for region in REGIONS}
    total = 0
    with tempfile.TemporaryDirectory() as folder:
        for frame, sparse, truth in drive_frames(data_dir, frames):
            masks = regions(sparse, truth)
            total += int(np.isfinite(truth).sum())
            for region in REGIONS:
                counts[region] += int(masks[region].sum())
            for method in methods:
                (dense, info), wall, whole, cpu = timed_runs(
                    lambda name, options, steps: complete_depth(sparse, reconstructor=name, **options, **steps),
                    lambda result: result[1].wall_s, method, repeats, l1_iterations)
                times[method].append(wall)
                whole_times[method].append(whole)
                cpu_times[method].append(cpu)
                iterations[method].append(info.iterations)
                path = write_depth_png(Path(folder) / f"method{methods.index(method)}-{frame}.png",
                                       np.clip(dense, 0.0, None))
                written = read_depth_png_m(path)
                score = devkit_score(written, truth)
                per_image[method].append({key: score[key] for key in (*KEYS, "pixels_scored")})
                filled = devkit_fill(written)
                scored = np.isfinite(truth)
                squared[method] += float(np.sum((filled[scored] - truth[scored]) ** 2))
                for region in REGIONS:
                    mask = masks[region]
                    errors[method][region].append(filled[mask] - truth[mask])
                    inverse[method][region].append(1000.0 / truth[mask] - 1000.0 / np.maximum(filled[mask], 1e-3))
    table = []
    for method in methods:
        summary = mean_per_image(per_image[method])
        row = {"method": method, **{key: summary[key] for key in KEYS},
               "time_ms": 1000.0 * float(np.median(times[method])),
               "whole_ms": 1000.0 * float(np.median(whole_times[method])),
               "cpu_ms": 1000.0 * float(np.median(cpu_times[method])),
               "iterations": float(np.median(iterations[method])), "regions": {}}
        # The regions overlap (a far pixel may be at an edge): shares are of the whole image's error.
        squared_total = squared[method]
        for region in REGIONS:
            error = np.concatenate(errors[method][region])
            inv = np.concatenate(inverse[method][region])
            if error.size == 0:
                continue
            row["regions"][region] = {
                "rmse_mm": 1000.0 * float(np.sqrt(np.mean(error ** 2))), "mae_mm": 1000.0 * float(np.mean(np.abs(error))),
                "irmse_per_km": float(np.sqrt(np.mean(inv ** 2))), "imae_per_km": float(np.mean(np.abs(inv))),
                "share_of_squared_error": float(np.sum(error ** 2)) / squared_total}
        table.append(row)
    return table, {region: counts[region] / total for region in REGIONS}, total


def object_rows(data_dir, methods, repeats, l1_iterations):
    scene = load_scene("kitti/000000/camera", data_dir=data_dir)
    rows = []
    for method in methods:
        record, wall, whole, cpu = timed_runs(
            lambda name, options, steps: complete_heldout(scene, reconstructor=name, heldout_share=0.2, rng=0,
                                                          **options, **steps),
            lambda result: result["reconstruct_s"], method, repeats, l1_iterations)
        rows.append({"method": method, **{key: record[key] for key in KEYS},
                     "time_ms": 1000.0 * wall, "whole_ms": 1000.0 * whole, "cpu_ms": 1000.0 * cpu,
                     "iterations": record["iterations"]})
    return rows


def _ratio(value, base):
    return f"{value / base:.2f}x" if base else "-"


def print_table(title, rows, baseline_row):
    print(f"\n{title}")
    print("| method | RMSE mm | MAE mm | iRMSE 1/km | iMAE 1/km | delta1 % | time ms | whole ms | cpu ms | iterations | "
          "RMSE / base | MAE / base | time / base |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in rows:
        print(f"| {row['method']} | {row['rmse_mm']:.0f} | {row['mae_mm']:.0f} | {row['irmse_per_km']:.2f} | "
              f"{row['imae_per_km']:.2f} | {100 * row['delta1']:.2f} | {row['time_ms']:.1f} | {row['whole_ms']:.1f} | "
              f"{row['cpu_ms']:.1f} | "
              f"{row['iterations']:g} | "
              f"{_ratio(row['rmse_mm'], baseline_row['rmse_mm'])} | {_ratio(row['mae_mm'], baseline_row['mae_mm'])} | "
              f"{_ratio(row['time_ms'], baseline_row['time_ms'])} |")


def print_regions(rows, shares):
    print("\nBy region (pooled over the frames' ground-truth pixels; share = the region's share of the pixels, "
          "err = its share of the method's squared error)")
    header = " | ".join(f"{region} ({100 * shares[region]:.1f} %) RMSE / MAE mm, err" for region in REGIONS)
    print(f"| method | {header} |")
    print("| --- |" + " --- |" * len(REGIONS))
    for row in rows:
        cells = []
        for region in REGIONS:
            cell = row["regions"].get(region)
            cells.append("-" if cell is None else f"{cell['rmse_mm']:.0f} / {cell['mae_mm']:.0f}, "
                                                  f"{100 * cell['share_of_squared_error']:.0f} %")
        print(f"| {row['method']} | " + " | ".join(cells) + " |")


def iteration_rows(data_dir, repeats):
    """Milliseconds per L1-TV2 iteration (median), kernel and numpy, per variant (module notes, 4)."""
    from sparsescan.completion import prepare_scan, sparse_depth_scene
    from sparsescan.reconstruct.biharmonic import biharmonic
    from sparsescan.reconstruct.l1_tv2 import L1TV2Solver
    from sparsescan.reconstruct.interpolate import sample_pattern

    _, sparse, _ = next(drive_frames(data_dir, (8,)))
    acquisition = prepare_scan(sparse_depth_scene(sparse)).acquisition
    pattern = sample_pattern(acquisition)
    start = biharmonic(acquisition)[0]
    rows = []
    for variant in ("L1", "L1-diag"):
        row = {"variant": variant}
        for engine in ("native", "numpy"):
            solver = L1TV2Solver(acquisition.shape, pattern.indices, pattern.values, variant=variant,
                                 initial=start, engine=engine)
            for _ in range(20):
                solver.step()
            steps = []
            for _ in range(repeats * 50):
                began = time.perf_counter()
                solver.step()
                steps.append(time.perf_counter() - began)
            row[engine] = 1000.0 * float(np.median(steps))
        rows.append(row)
    return acquisition.shape, rows


def visibility_rows(data_dir, frames, repeats):
    """Per frame: milliseconds of the visibility step (median), kernel and numpy (module notes, 5)."""
    from sparsescan.visibility import hidden_returns

    rows = []
    for frame, sparse, _ in drive_frames(data_dir, frames):
        row = {"frame": frame, "returns": int(np.count_nonzero(sparse > 0))}
        masks = {}
        for engine in ("native", "numpy"):
            calls = []
            for _ in range(repeats * 10):
                began = time.perf_counter()
                masks[engine] = hidden_returns(sparse, engine=engine)
                calls.append(time.perf_counter() - began)
            row[engine] = 1000.0 * float(np.median(calls))
        row["hidden"] = int(masks["native"].sum())
        row["same"] = bool(np.array_equal(masks["native"], masks["numpy"]))
        rows.append(row)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--data-dir", default=None)
    parser.add_argument("--frames", default=None, help="Drive frames, comma-separated (default 5-14).")
    parser.add_argument("--methods", default=None, help=f"Comma-separated (default {','.join(METHODS)}).")
    parser.add_argument("--repeats", type=int, default=None, help="Runs per frame and method (default 3; quick 1).")
    parser.add_argument("--l1-iterations", type=int, default=None,
                        help="l1-tv2's and l1-tv2-diag's cap (default their own; quick 100).")
    parser.add_argument("--json", default=None, help="Also write the tables as JSON to this file.")
    parser.add_argument("--iteration", action="store_true", help="Time one L1-TV2 iteration alone (module notes, 4).")
    parser.add_argument("--visibility", action="store_true", help="Time the visibility step alone (module notes, 5).")
    args = parser.parse_args(argv)
    data_dir = resolve_data_dir(args.data_dir)
    if args.iteration:
        shape, rows = iteration_rows(data_dir, args.repeats or 3)
        print(f"\nOne L1-TV2 iteration at {shape[1]} x {shape[0]} (frame 8's scan), median ms, one core")
        print("| variant | kernel ms | numpy ms | numpy / kernel |")
        print("| --- | --- | --- | --- |")
        for row in rows:
            print(f"| {row['variant']} | {row['native']:.3f} | {row['numpy']:.3f} | {row['numpy'] / row['native']:.2f}x |")
        return 0
    frames = tuple(int(v) for v in args.frames.split(",")) if args.frames else (QUICK_FRAMES if args.quick else FRAMES)
    if args.visibility:
        rows = visibility_rows(data_dir, frames, args.repeats or 3)
        print("\nThe visibility step (visibility.hidden_returns) on each frame's sparse input, 1216 x 352, median ms, one core")
        print("| frame | returns | hidden | kernel ms | numpy ms | numpy / kernel | same mask |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for row in rows:
            print(f"| {row['frame']} | {row['returns']} | {row['hidden']} | {row['native']:.3f} | {row['numpy']:.3f} | "
                  f"{row['numpy'] / row['native']:.1f}x | {'yes' if row['same'] else 'NO'} |")
        return 0
    methods = tuple(args.methods.split(",")) if args.methods else METHODS
    if BASELINE not in methods:
        methods = (BASELINE, *methods)
    repeats = args.repeats or (1 if args.quick else 3)
    l1_iterations = args.l1_iterations or (100 if args.quick else None)
    start = time.perf_counter()
    drive_table, shares, pixels = drive_rows(data_dir, frames, methods, repeats, l1_iterations)
    base = next(row for row in drive_table if row["method"] == BASELINE)
    print_table(f"KITTI raw drive 0009, frames {','.join(map(str, frames))}: 1216 x 352, semi-dense ground truth "
                f"({pixels} pixels), devkit scoring (mean per image); time per frame, one core", drive_table, base)
    print_regions(drive_table, shares)
    object_table = object_rows(data_dir, methods, repeats, l1_iterations)
    base = next(row for row in object_table if row["method"] == BASELINE)
    print_table("KITTI object frame 000000 (1224 x 370): 80 % of the returns in, scored on the 20 % held out (seed 0)",
                object_table, base)
    print(f"\n{time.perf_counter() - start:.0f} s in all")
    if args.json:
        Path(args.json).write_text(json.dumps({"drive": drive_table, "region_shares": shares,
                                               "object_frame": object_table}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
