"""KITTI benchmark: the shared frame's range image sampled by grid and k-NN, and the camera plane
completed from held-out returns, in metres, with times.

    python benchmarks/bench_kitti.py [--quick] [--data-dir DIR] [--l1-iterations N] [--json OUT]

1. Range image (``kitti/000000/range``: 65 beams x 502 azimuth bins over the front 90 degrees):
   for xi = 0.1, 0.2, 0.3, the grid and the k-NN sampler (its defaults, seed 0), each
   reconstructed by nearest, linear and l1-tv2 (capped at ``--l1-iterations``); RMSE and MAE in
   metres over the range image's known cells (measured ones included, as ``sparsescan run``
   scores), PSNR on [0, 1], reconstruction wall time.
2. Camera plane (``kitti/000000/camera``, 1224x370): 80 % of the projected returns as input,
   20 % held out (seed 0), per reconstructor; the field metrics on the held-out returns (RMSE,
   MAE in metres, iRMSE, iMAE in 1/km, delta1), wall time.

One core (thread counts pinned before numpy loads); every interpolation run is cold (the
triangulation cache is cleared). ``--quick``: xi = 0.2 only and l1-tv2 capped at 100 iterations.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from sparsescan.completion import complete_heldout  # noqa: E402
from sparsescan.data import load_scene  # noqa: E402
from sparsescan.metrics import field_score  # noqa: E402
from sparsescan.reconstruct import reconstruct  # noqa: E402
from sparsescan.reconstruct.interpolate import clear_pattern_cache  # noqa: E402
from sparsescan.sampling import sample  # noqa: E402

RATIOS = (0.1, 0.2, 0.3)
SAMPLERS = ("grid", "knn")
RECONSTRUCTORS = ("nearest", "linear", "l1-tv2")


def _options(method, l1_iterations):
    return {"max_iterations": l1_iterations} if method == "l1-tv2" else {}


def range_image_rows(scene, ratios, l1_iterations):
    rows = []
    for ratio in ratios:
        for sampler in SAMPLERS:
            acq = sample(scene, sampler, ratio=ratio, rng=0)
            for method in RECONSTRUCTORS:
                clear_pattern_cache()
                start = time.perf_counter()
                depth, info = reconstruct(acq, method=method, **_options(method, l1_iterations))
                wall = time.perf_counter() - start
                scores = field_score(depth, scene)
                rows.append({"ratio": ratio, "sampler": sampler, "reconstructor": method,
                             "samples": acq.samples, "rmse_m": scores["rmse_mm"] / 1000,
                             "mae_m": scores["mae_mm"] / 1000, "psnr_db": scores["psnr_db"],
                             "iterations": info.iterations, "wall_s": wall})
    return rows


def camera_rows(scene, l1_iterations):
    rows = []
    for method in RECONSTRUCTORS:
        clear_pattern_cache()
        record = complete_heldout(scene, reconstructor=method, heldout_share=0.2, rng=0,
                                  **_options(method, l1_iterations))
        rows.append({key: value for key, value in record.items() if key not in ("depth", "heldout")})
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--data-dir", default=None)
    parser.add_argument("--l1-iterations", type=int, default=None, help="l1-tv2's cap (default 500; quick 100).")
    parser.add_argument("--json", default=None, help="Also write the rows as JSON to this file.")
    args = parser.parse_args(argv)
    l1_iterations = args.l1_iterations or (100 if args.quick else 500)
    ratios = (0.2,) if args.quick else RATIOS
    range_scene = load_scene("kitti/000000/range", data_dir=args.data_dir)
    camera = load_scene("kitti/000000/camera", data_dir=args.data_dir)

    print(f"range image {range_scene.shape[0]}x{range_scene.shape[1]} (beams x azimuth bins), "
          f"{range_scene.metadata['fill_share']:.1%} of cells filled; l1-tv2 capped at {l1_iterations} iterations")
    print(f"{'xi':>4} {'sampler':>7} {'method':>8} {'samples':>7} {'RMSE m':>8} {'MAE m':>7} {'PSNR dB':>8} "
          f"{'iters':>5} {'time s':>7}")
    ranged = range_image_rows(range_scene, ratios, l1_iterations)
    for row in ranged:
        print(f"{row['ratio']:>4.1f} {row['sampler']:>7} {row['reconstructor']:>8} {row['samples']:>7} "
              f"{row['rmse_m']:>8.3f} {row['mae_m']:>7.3f} {row['psnr_db']:>8.2f} {row['iterations']:>5} "
              f"{row['wall_s']:>7.3f}")

    print(f"\ncamera plane {camera.shape[1]}x{camera.shape[0]}, {int(camera.valid.sum())} projected returns; "
          "80 % input, 20 % held out (seed 0)")
    print(f"{'method':>8} {'RMSE m':>7} {'MAE m':>7} {'iRMSE/km':>9} {'iMAE/km':>8} {'delta1':>7} {'iters':>5} {'time s':>7}")
    completed = camera_rows(camera, l1_iterations)
    for row in completed:
        print(f"{row['reconstructor']:>8} {row['rmse_mm'] / 1000:>7.3f} {row['mae_mm'] / 1000:>7.3f} "
              f"{row['irmse_per_km']:>9.3f} {row['imae_per_km']:>8.3f} {row['delta1']:>7.4f} "
              f"{row['iterations']:>5} {row['reconstruct_s']:>7.3f}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"range_image": ranged, "camera_heldout": completed}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
