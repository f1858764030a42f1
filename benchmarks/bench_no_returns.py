"""The k-NN sampler where many samples return nothing (issue 23 item 6), against the grid.

    .venv/bin/python benchmarks/bench_no_returns.py [--quick]

At xi = 0.2, PSNR over the known pixels (l1-tv2 and biharmonic reconstructions) of the grid and
of the k-NN sampler (mean over seeds), and the share of the k-NN sampler's refined samples that
land on pixels returning nothing, side by side for the gradient rule of docs/kernel.md §2 (an
unknown sample is like the outside of the image) and the v1 rule it replaced (a no-return
counted as depth 0; numpy engine with v1's gradient put in place for the run). Scenes: the KITTI
range image (10.6 % no returns), Middlebury Art and Aloe with no-return cells of radius <= 4 / 8
pixels on 30 % / 50 % of them (when $SPARSESCAN_DATA has them), and far synthetic scenes (depth
0.6-0.9, an outdoor background) with 30-50 % no-return cells, made here.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from unittest import mock

import numpy as np

import sparsescan
from sparsescan.metrics import psnr
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling.kernel import pipeline
from sparsescan.scene import scene_from_array

XI = 0.2
METHODS = ("l1-tv2", "biharmonic")


def v1_gradient(x: np.ndarray) -> np.ndarray:
    """The v1 gradient: a no-return counted as 0.0, then numpy's differences."""
    x = np.nan_to_num(np.asarray(x, dtype=np.float64), nan=0.0)
    gy, gx = np.gradient(x) if min(x.shape) > 1 else (np.zeros_like(x), np.zeros_like(x))
    return np.sqrt(gx * gx + gy * gy)


def with_no_returns(depth: np.ndarray, share: float, radius: int, name: str) -> sparsescan.Scene:
    """``depth`` with discs of radius 1..``radius`` set to NaN until ``share`` of it is."""
    depth = depth.copy()
    rng = np.random.default_rng(0)
    rows, cols = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
    hole = np.zeros(depth.shape, dtype=bool)
    while hole.mean() < share:
        r0, c0 = rng.integers(0, depth.shape[0]), rng.integers(0, depth.shape[1])
        hole |= (rows - r0) ** 2 + (cols - c0) ** 2 < int(rng.integers(1, radius + 1)) ** 2
    depth[hole] = np.nan
    return scene_from_array(depth, name=name)


def scenes() -> list[sparsescan.Scene]:
    found = []
    data = os.environ.get("SPARSESCAN_DATA")
    if data and Path(data, "kitti").is_dir():
        found.append(sparsescan.load_scene("kitti/000000/range", data_dir=data))
    if data and Path(data, "middlebury").is_dir():
        for name, share, radius in (("middlebury/2005/Art", 0.3, 4), ("middlebury/2006/Aloe", 0.5, 8)):
            depth = sparsescan.load_scene(name, data_dir=data).depth
            found.append(with_no_returns(depth, share, radius, f"{name}, {share:.0%} no returns"))
    for name, share, radius in (("synthetic/planes", 0.3, 3), ("synthetic/planes", 0.5, 4), ("synthetic/ellipse", 0.5, 4)):
        depth = 0.6 + 0.3 * sparsescan.load_scene(f"{name}?shape=96x128").depth
        found.append(with_no_returns(depth, share, radius, f"{name} far, {share:.0%} no returns"))
    return found


def score(scene: sparsescan.Scene, method: str, seed: int, *, reconstructor: str, engine: str | None) -> tuple[float, float]:
    """PSNR of one acquisition's reconstruction, and its refined samples' share on no-returns."""
    options = {"engine": engine} if method == "knn" and engine else {}
    acquisition = sparsescan.sample(scene, method, ratio=XI, rng=seed, **options)
    estimate, _ = reconstruct(acquisition, method=reconstructor)
    unknown = ~scene.valid.ravel()
    refined = [stage.indices for stage in acquisition.stages if stage.name != "pilot"]
    on_unknown = float(unknown[np.concatenate(refined)].mean()) if refined else float("nan")
    return psnr(np.clip(estimate, 0, 1), scene.depth, mask=scene.valid), on_unknown


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two seeds instead of three")
    args = parser.parse_args(argv)
    seeds = (1, 2) if args.quick else (1, 2, 3)
    print(f"xi = {XI}; k-NN: mean of seeds {seeds}; PSNR (dB) over known pixels; 'on unknown': share of "
          f"the refined samples on pixels that return nothing")
    print(f"{'scene':44} {'no ret.':>7} {'method':>10} {'grid':>6} {'knn now':>8} {'knn v1':>7} "
          f"{'on unknown now / v1':>20}")
    for scene in scenes():
        for reconstructor in METHODS:
            grid, _ = score(scene, "grid", 0, reconstructor=reconstructor, engine=None)
            now = [score(scene, "knn", seed, reconstructor=reconstructor, engine=None) for seed in seeds]
            with mock.patch.object(pipeline, "gradient_magnitude", v1_gradient):
                old = [score(scene, "knn", seed, reconstructor=reconstructor, engine="numpy") for seed in seeds]
            knn_now, knn_old = np.mean([p for p, _ in now]), np.mean([p for p, _ in old])
            print(f"{scene.name:44} {(~scene.valid).mean():7.1%} {reconstructor:>10} {grid:6.2f} {knn_now:8.2f} "
                  f"{knn_old:7.2f} {np.mean([u for _, u in now]):9.1%} / {np.mean([u for _, u in old]):.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
