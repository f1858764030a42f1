"""Streaming single-pass k-NN expanding sampling (beyond the paper; docs/kernel.md §7).

The two-pass sampler (Alg. 1) measures the whole pilot grid, then solves tau on its gradient,
then measures the refinement. A scanner that sweeps row by row would rather refine as it goes:
pilot row r's representatives are drawn, and their k-NN neighbours measured, as soon as pilot
row r + 1 is in. tau is carried from the previous frame (``tau=...``) or estimated while
streaming; the rule, and why the pattern matches the two-pass sampler's for the same tau, is in
:mod:`sparsescan.sampling.kernel.streaming`. What the single pass costs in PSNR is measured by
``benchmarks/bench_native.py --streaming``.

``knn_streaming_sampler`` (its entry) runs the refinement against a sensor, in the interleaved order a real
scan would use: with ``engine="native"`` the Rust kernel's row-by-row ``Streamer``, with
``engine="numpy"`` the numpy reference ``kernel.streaming.stream_refine`` (bit-identical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import RngLike, seed_from_rng, warn_at_caller
from ..budget import eta_for
from ..engine import native_kernel, resolve_engine
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import ENGINE, K, KNN_ALPHA, NEIGHBOURHOOD, RATIO, NeighbourhoodChecks
from .kernel.expand import expand_representatives
from .kernel.grid import grid_axes, grid_indices
from .kernel.streaming import stream_refine
from .knn import knn_layout
from .sampler import SamplerResult, declares


#: Below this share of its budget xi a streaming frame warns that it underspent (RuntimeWarning).
UNDERSPENT_SHARE = 0.8


@dataclass(frozen=True)
class KnnStreamingOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the streaming k-NN sampler (:data:`knn_streaming_sampler`)."""

    ratio: float = option(**RATIO)
    k: int = option(4, **K)
    neighbourhood: str | None = option(None, **NEIGHBOURHOOD)
    alpha: float = option(0.5, **KNN_ALPHA)
    tau: float | None = option(None, check="nonnegative", optional=True,
                               help="tau carried from the previous frame (default: estimated while streaming).")
    engine: str | None = option(None, **ENGINE)


@declares("knn-streaming", KnnStreamingOptions, pattern_kind="representatives", memory_model="knn", randomised=True,
          layout=knn_layout, label="k-NN streaming",
          help="Alg. 1 in a single pass: each pilot row refined as the next one is measured.")
def knn_streaming_sampler(lidar: SimulatedLidar, options: KnnStreamingOptions, rng: RngLike) -> SamplerResult:
    """Alg. 1's budget and pattern with a single pass: pilot row r + 1 is measured, then the
    refinement of pilot row r. ``tau`` None estimates tau while streaming; a number carries it
    (e.g. ``previous.info["tau_end"]`` of the previous frame)."""
    ratio, k, neighbourhood, alpha, tau = options.ratio, options.k, options.neighbourhood, options.alpha, options.tau
    assert neighbourhood is not None  # the record's check() has resolved None to k's default
    engine = resolve_engine(options.engine)
    seed = seed_from_rng(rng)
    lidar.reset_clock()
    rows, cols = grid_axes(lidar.shape, alpha * ratio, minimum=2)
    nh, nw = rows.size, cols.size
    count = int(min(max(math.floor(eta_for(alpha, k) * nh * nw + 0.5), 0), nh * nw))
    pilot_rows = [grid_indices(rows[r:r + 1], cols, lidar.shape[1]) for r in range(nh)]
    if engine == "native":
        selected, last_tau = _stream_native(lidar, pilot_rows, rows, cols, count=count,
                                            neighbourhood=neighbourhood, seed=seed, tau=tau)
    else:
        selected, last_tau = _stream_numpy(lidar, pilot_rows, rows, cols, count=count,
                                           neighbourhood=neighbourhood, seed=seed, tau=tau)
    achieved = lidar.measured_indices.size / lidar.size
    if achieved < UNDERSPENT_SHARE * ratio:
        # A running tau has nothing to draw on where the scene is flat so far: say so rather than
        # hand back a frame that silently spent less than its budget.
        warn_at_caller(
            f"knn-streaming spent {achieved:.4g} of the budget xi={ratio:g} ({int(np.count_nonzero(selected))} "
            f"of {count} representatives drawn): the running tau estimate saw too little gradient "
            "(a flat scene?); pass tau= (e.g. a previous frame's info['tau_end']) or use sampler 'knn'",
            RuntimeWarning)
    return SamplerResult(
        ratio, pattern_code=np.asarray(selected, dtype=bool), params={"seed": seed},
        info={"tau_end": float(last_tau), "engine": engine, "representatives_target": count,
              "representatives_selected": int(np.count_nonzero(selected)), "grid_rows": nh,
              "grid_cols": nw},
    )


def _stream_native(lidar: SimulatedLidar, pilot_rows: list, rows: np.ndarray, cols: np.ndarray, *, count: int,
                   neighbourhood: str, seed: int, tau: float | None) -> tuple[np.ndarray, float]:
    """The kernel's row-by-row ``Streamer``: each push costs O(len(cols)), so the sensor's clock
    (t_pos) sees what a scanner running the kernel would."""
    height, width = lidar.shape
    streamer = native_kernel().Streamer(rows, cols, height, width, count=count, neighbourhood=neighbourhood,
                                        seed=seed, tau=tau)
    for pilot in pilot_rows:
        batch = streamer.push_row(lidar.measure(pilot, stage="pilot"))  # the previous pilot row's refinement
        if batch.size:
            lidar.measure(batch, stage="refinement")
    batch = streamer.finish()
    if batch.size:
        lidar.measure(batch, stage="refinement")
    # finish() has run: the kernel has set S_eta and the last row's tau.
    selected, tau_end = streamer.selected, streamer.tau
    assert selected is not None and tau_end is not None
    return np.asarray(selected, dtype=bool), float(tau_end)


def _stream_numpy(lidar: SimulatedLidar, pilot_rows: list, rows: np.ndarray, cols: np.ndarray, *, count: int,
                  neighbourhood: str, seed: int, tau: float | None) -> tuple[np.ndarray, float]:
    """The numpy reference: it has no row-by-row state, so after every pilot row it re-runs the
    whole refinement and emits the new prefix of S2 (the same pattern, quadratic in the rows)."""
    height, width = lidar.shape
    nh, nw = rows.size, cols.size
    # Rows not measured yet hold 0: pilot row r's draws read rows up to r + 1 only (its central
    # differences and the running sums), so they are final once row r + 1 is in.
    x1 = np.zeros((nh, nw))
    x1[0] = lidar.measure(pilot_rows[0], stage="pilot")
    emitted = 0
    selected, s2, last_tau = None, np.zeros(0, dtype=np.int64), 0.0
    for r in range(nh):
        if r + 1 < nh:
            x1[r + 1] = lidar.measure(pilot_rows[r + 1], stage="pilot")
        selected, s2, last_tau = stream_refine(x1, rows, cols, height, width, count=count,
                                               neighbourhood=neighbourhood, seed=seed, tau=tau, engine="numpy")
        done = np.asarray(selected, dtype=bool).reshape(nh, nw).copy()
        done[r + 1:] = False
        # S2 of the representatives of rows 0..r is a prefix of S2: the expansion only looks back.
        end = expand_representatives(done, rows, cols, neighbourhood, (height, width)).size
        if end > emitted:
            lidar.measure(np.asarray(s2[emitted:end], dtype=np.int64), stage="refinement")
            emitted = end
    return np.asarray(selected, dtype=bool), float(last_tau)
