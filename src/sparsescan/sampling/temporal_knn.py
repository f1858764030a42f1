"""The ablation of the temporal planner: the paper's pilot-and-expand operator fed by the prediction.

Alg. 1 measures a pilot grid and expands k neighbours around the representatives drawn on its
gradient. Here the pilot's values are not measured but read off the previous frame brought
forward (:mod:`.bring_forward`), so the pilot grid, the draw and the expansion are all known
before the sweep, and the whole frame is measured in one sweep, as the temporal planner's is.
It differs from the planner (:mod:`.temporal`) in where the budget goes: at the resolution of the
pilot grid (each representative's k neighbours) rather than on single cells at full resolution.
``benchmarks/bench_sequences.py`` sets the two side by side, to show where the planner's gain
comes from. The first frame, a lost pose or a scene cut falls back to the k-NN sampler.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import RngLike, seed_from_rng
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .bring_forward import Prediction, fill_from_nearest
from ..budget import eta_for
from .declarations import DRAW, K, KNN_ALPHA, NEIGHBOURHOOD, RATIO, NeighbourhoodChecks
from .kernel.grid import grid_pattern
from .kernel.pipeline import refine_knn
from .previous import PreviousFrame
from .sampler import SamplerResult, declares
from .temporal import predict_for_receiver, predict_or_fall_back


@dataclass(frozen=True)
class TemporalKnnOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the prediction-fed k-NN sampler; see :mod:`sparsescan.sampling.temporal_knn`."""

    ratio: float = option(**RATIO)
    k: int = option(4, **K)
    neighbourhood: str | None = option(None, **NEIGHBOURHOOD)
    alpha: float = option(0.5, **KNN_ALPHA)
    draw: str = option("random", **DRAW)


def _plan(prediction: Prediction, shape: tuple[int, int], options: TemporalKnnOptions,
          seed: int) -> tuple[NDArray[np.int64], NDArray[np.bool_], float, int]:
    """Pilot and expansion (raster order), S_eta, tau and the representatives' count, on the prediction."""
    height, width = shape
    rows, cols, pilot = grid_pattern(shape, options.alpha * options.ratio, minimum=2)
    predicted = fill_from_nearest(prediction.range_m, prediction.returns)
    if not prediction.returns.any():
        predicted = np.zeros(shape)
    x1 = predicted[np.ix_(rows, cols)]
    count = int(min(max(math.floor(eta_for(options.alpha, options.k) * pilot.size + 0.5), 0), pilot.size))
    selected, s2, tau, _ = refine_knn(x1, rows, cols, height, width, count=count,
                                      neighbourhood=options.neighbourhood, draw=options.draw, seed=seed)
    cells = np.concatenate([pilot, s2])
    cells.sort()
    return cells, selected, float(tau), count


def replan_temporal_knn(shape: tuple[int, int], params: Mapping[str, Any], *, previous: PreviousFrame,
                        pose: ArrayLike | None = None, timestamp: float | None = None) -> NDArray[np.int64]:
    """The prediction-fed k-NN plan rebuilt by a receiver (the registry entry's ``replan``; see
    :func:`sparsescan.sampling.temporal.replan_temporal` for the parameters): the same draw from
    the stored seed."""
    options = TemporalKnnOptions.from_options(
        {key: params[key] for key in ("ratio", "k", "neighbourhood", "alpha", "draw") if key in params},
        owner="a temporal-knn frame's params")
    seed = params.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ValueError(f"params['seed'] must be the sender's seed (an integer >= 0); got {seed!r}")
    prediction = predict_for_receiver(shape, params, previous=previous, pose=pose, timestamp=timestamp)
    return _plan(prediction, shape, options, seed)[0]


@declares("temporal-knn", TemporalKnnOptions, pattern_kind="predicted", memory_model="temporal", randomised=True,
          uses_previous=True, replan=replan_temporal_knn, label="k-NN on the prediction",
          help="One sweep: Alg. 1's pilot and expansion drawn on the previous frame brought forward.")
def temporal_knn_sampler(lidar: SimulatedLidar, options: TemporalKnnOptions, rng: RngLike,
                         previous: PreviousFrame | None = None) -> SamplerResult:
    """Alg. 1's pilot, draw and expansion on the predicted frame, measured in one sweep (the
    draw's seed is stored, so a receiver redraws it), or the k-NN sampler's frame where there is
    nothing to bring forward (``info["fallback"]`` names the reason)."""
    prediction, fallback = predict_or_fall_back(lidar, previous, options.ratio, rng)
    if prediction is None or previous is None:
        assert fallback is not None
        return fallback
    seed = seed_from_rng(rng)
    cells, selected, tau, count = _plan(prediction, lidar.shape, options, seed)
    lidar.measure(cells, stage="sweep")
    return SamplerResult(options.ratio, params={"seed": seed, "previous_crc": previous.checksum()},
                         info={"fallback": None, "tau": float(tau), "representatives_target": count,
                               "representatives_selected": int(np.count_nonzero(selected))})


__all__ = ["TemporalKnnOptions", "replan_temporal_knn", "temporal_knn_sampler"]
