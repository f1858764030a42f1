"""Streaming single-pass k-NN expanding sampling (beyond the paper; docs/kernel.md §7).

The two-pass sampler (Alg. 1) measures the whole pilot grid, then solves tau on its gradient,
then measures the refinement. A scanner that sweeps row by row would rather refine as it goes:
pilot row r's representatives are drawn, and their k-NN neighbours measured, as soon as pilot
row r + 1 is in. tau is carried from the previous frame (``tau=...``, or ``carry_tau=True`` in the
frame loop) or estimated while streaming; the rule, and why the pattern matches the two-pass
sampler's for the same tau, is in :mod:`sparsescan.sampling.kernel.streaming`.

What to carry is the previous frame's *solved* tau, ``info["tau_solved"]``: the root of eq. 8 on
that frame's whole pilot gradient, solved once the frame is in (O(M_alpha)). ``info["tau_end"]``,
the running estimate at the last pilot row, is no frame's tau: it is what the last row needed for
the budget still unspent there, and carried to the next frame it overspends (1.6x on the shared
drive; ``benchmarks/bench_sequences.py --streaming-tau`` measures both). What the single pass costs in PSNR is measured by
``benchmarks/bench_native.py --streaming``.

``knn_streaming_sampler`` (its entry) runs the refinement against a sensor, in the interleaved order a real
scan would use: with ``engine="native"`` the Rust kernel's row-by-row ``Streamer``, with
``engine="numpy"`` the numpy reference ``kernel.streaming.stream_refine`` (bit-identical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._validate import RngLike, seed_from_rng, warn_at_caller
from ..budget import eta_for
from ..engine import native_kernel, resolve_engine
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import ENGINE, K, KNN_ALPHA, NEIGHBOURHOOD, RATIO, NeighbourhoodChecks
from .kernel.expand import expand_representatives
from .kernel.grid import grid_axes, grid_indices
from .kernel.gradient import gradient_magnitude
from .kernel.streaming import stream_refine
from .kernel.tau import solve_tau
from .knn import knn_layout
from .sampler import SamplerResult, declares

if TYPE_CHECKING:
    from .previous import PreviousFrame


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
    carry_tau: bool = option(False, check="flag",
                             help="In a sequence, use the previous knn-streaming frame's solved tau (info['tau_solved']).")
    engine: str | None = option(None, **ENGINE)


@declares("knn-streaming", KnnStreamingOptions, pattern_kind="representatives", memory_model="knn", randomised=True,
          layout=knn_layout, label="k-NN streaming", uses_previous=True,
          help="Alg. 1 in a single pass: each pilot row refined as the next one is measured.")
def knn_streaming_sampler(lidar: SimulatedLidar, options: KnnStreamingOptions, rng: RngLike,
                          previous: PreviousFrame | None = None) -> SamplerResult:
    """Alg. 1's budget and pattern with a single pass: pilot row r + 1 is measured, then the
    refinement of pilot row r. ``tau`` None estimates tau while streaming; a number carries it
    (e.g. ``previous.info["tau_solved"]`` of the previous frame); with ``carry_tau`` the
    ``previous`` frame's solved tau is used where it has one (a first frame, or one after another
    sampler's, estimates tau while streaming)."""
    ratio, k, neighbourhood, alpha, tau = options.ratio, options.k, options.neighbourhood, options.alpha, options.tau
    if options.carry_tau and previous is not None and previous.acquisition.sampler == "knn-streaming":
        carried = previous.acquisition.info.get("tau_solved")
        tau = carried if isinstance(carried, float) and math.isfinite(carried) else tau
    assert neighbourhood is not None  # the record's check() has resolved None to k's default
    engine = resolve_engine(options.engine)
    seed = seed_from_rng(rng)
    lidar.reset_clock()
    rows, cols = grid_axes(lidar.shape, alpha * ratio, minimum=2)
    nh, nw = rows.size, cols.size
    count = int(min(max(math.floor(eta_for(alpha, k) * nh * nw + 0.5), 0), nh * nw))
    pilot_rows = [grid_indices(rows[r:r + 1], cols, lidar.shape[1]) for r in range(nh)]
    if engine == "native":
        selected, last_tau, x1 = _stream_native(lidar, pilot_rows, rows, cols, count=count,
                                                neighbourhood=neighbourhood, seed=seed, tau=tau)
    else:
        selected, last_tau, x1 = _stream_numpy(lidar, pilot_rows, rows, cols, count=count,
                                               neighbourhood=neighbourhood, seed=seed, tau=tau)
    # The frame's own tau, now that its whole pilot is in: what the next frame should carry.
    solved, _ = solve_tau(gradient_magnitude(x1).ravel(), count)
    achieved = lidar.measured_indices.size / lidar.size
    if achieved < UNDERSPENT_SHARE * ratio:
        # A running tau has nothing to draw on where the scene is flat so far: say so rather than
        # hand back a frame that silently spent less than its budget.
        warn_at_caller(
            f"knn-streaming spent {achieved:.4g} of the budget xi={ratio:g} ({int(np.count_nonzero(selected))} "
            f"of {count} representatives drawn): the running tau estimate saw too little gradient "
            "(a flat scene?); pass tau= (a previous frame's info['tau_solved']), carry_tau=True in a sequence, "
            "or use sampler 'knn'",
            RuntimeWarning)
    return SamplerResult(
        ratio, pattern_code=np.asarray(selected, dtype=bool), params={"seed": seed},
        info={"tau_end": float(last_tau), "tau_solved": float(solved), "engine": engine,
              "representatives_target": count,
              "representatives_selected": int(np.count_nonzero(selected)), "grid_rows": nh,
              "grid_cols": nw},
    )


def _stream_native(lidar: SimulatedLidar, pilot_rows: list, rows: np.ndarray, cols: np.ndarray, *, count: int,
                   neighbourhood: str, seed: int, tau: float | None) -> tuple[np.ndarray, float, np.ndarray]:
    """The kernel's row-by-row ``Streamer``: each push costs O(len(cols)), so the sensor's clock
    (t_pos) sees what a scanner running the kernel would. Returns S_eta, the last row's tau and
    the pilot image."""
    height, width = lidar.shape
    streamer = native_kernel().Streamer(rows, cols, height, width, count=count, neighbourhood=neighbourhood,
                                        seed=seed, tau=tau)
    x1 = np.empty((rows.size, cols.size))
    for r, pilot in enumerate(pilot_rows):
        x1[r] = lidar.measure(pilot, stage="pilot")
        batch = streamer.push_row(x1[r])  # the previous pilot row's refinement
        if batch.size:
            lidar.measure(batch, stage="refinement")
    batch = streamer.finish()
    if batch.size:
        lidar.measure(batch, stage="refinement")
    # finish() has run: the kernel has set S_eta and the last row's tau.
    selected, tau_end = streamer.selected, streamer.tau
    assert selected is not None and tau_end is not None
    return np.asarray(selected, dtype=bool), float(tau_end), x1


def _stream_numpy(lidar: SimulatedLidar, pilot_rows: list, rows: np.ndarray, cols: np.ndarray, *, count: int,
                  neighbourhood: str, seed: int, tau: float | None) -> tuple[np.ndarray, float, np.ndarray]:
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
    return np.asarray(selected, dtype=bool), float(last_tau), x1
