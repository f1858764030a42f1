"""The proposed sampler: a pilot grid, gradient sampling on the down-sampled image, and the k-NN
expanding operator (Alg. 1, Sec. IV-A/B, Fig. 3 and 5).

1. Pilot: a uniform grid S1 at ratio alpha * xi (eq. 25-26); its values form the down-sampled
   image x1 of M_alpha pixels (eq. 27).
2. Refinement: the gradient of x1; gradient sampling (eq. 6-8) of S_eta at ratio
   eta = (1 - alpha) / (k alpha) (eq. 29) among the M_alpha representatives; each selected
   representative expands to k neighbours (S2, exclusive of S1, clipped at the borders).
3. S = S1 + S2. The stored pattern is the S_eta bitmap of M_alpha bits (eq. 31).

The additive mode of Fig. 7-8 places a given extra fraction on top of a grid at xi0:
|S_eta| = extra * N / k.

This module drives the sensor: it measures the pilot grid, hands it to the refinement and
measures S2. ``KnnOptions`` and ``KnnAdditiveOptions`` are the samplers' options records and
``knn_sampler`` and ``knn_additive_sampler`` their entries. The refinement itself lives in
:mod:`sparsescan.sampling.kernel` (``pipeline.py``: ``refine_knn``; ``expand.py``: the
neighbourhoods of Fig. 3 and their reading; the arithmetic is docs/kernel.md).
``engine="numpy"`` runs that numpy reference, ``engine="native"`` the Rust kernel (bit-identical
for the same seed); :mod:`sparsescan.engine` chooses between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import RngLike, seed_from_rng
from ..budget import eta_for
from ..engine import native_kernel, resolve_engine
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import (DRAW, ENGINE, ITERATIONS, K, NEIGHBOURHOOD, PHASE, RATIO, SOLVER,
                           KNN_ALPHA, NeighbourhoodChecks, fraction_param, neighbourhood_param, phase_param)
from .kernel.grid import grid_pattern
from .kernel.pipeline import refine_knn
from .sampler import PatternLayout, SamplerResult, declares


@dataclass(frozen=True)
class KnnOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the k-NN sampler, Alg. 1 (:data:`knn_sampler`)."""

    ratio: float = option(**RATIO)
    k: int = option(4, **K)
    neighbourhood: str | None = option(None, **NEIGHBOURHOOD)
    alpha: float = option(0.5, **KNN_ALPHA)
    draw: str = option("random", **DRAW)
    solver: str = option("exact", **SOLVER)
    iterations: int = option(64, **ITERATIONS)
    engine: str | None = option(None, **ENGINE)
    phase: str = option("centred", **PHASE)


@dataclass(frozen=True)
class KnnAdditiveOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the additive k-NN sampler, Fig. 7-8 (:data:`knn_additive_sampler`)."""

    pilot_ratio: float = option(check="fraction", help="Ratio xi0 of the pilot grid (Fig. 7-8).")
    extra_ratio: float = option(check="fraction", help="Fraction of N added by k-NN expansion on top of the grid.")
    k: int = option(4, **K)
    neighbourhood: str | None = option(None, **NEIGHBOURHOOD)
    draw: str = option("random", **DRAW)
    solver: str = option("exact", **SOLVER)
    iterations: int = option(64, **ITERATIONS)
    engine: str | None = option(None, **ENGINE)
    phase: str = option("centred", **PHASE)

    def check(self) -> None:
        super().check()
        if self.extra_ratio > self.k * self.pilot_ratio:
            raise ValueError(f"extra_ratio={self.extra_ratio:g} needs more representatives than the pilot grid "
                             f"has: at most k * pilot_ratio = {self.k * self.pilot_ratio:g} with k={self.k}")


def knn_layout(params: Mapping[str, Any]) -> PatternLayout:
    """The pilot grid (at alpha * xi) and neighbourhood a stored k-NN frame's params fix."""
    neighbourhood = neighbourhood_param(params)
    ratio = fraction_param(params, "alpha") * fraction_param(params, "ratio")
    if not ratio > 0.0:
        raise ValueError(f"the pilot ratio alpha * ratio underflows to {ratio!r}")
    return PatternLayout(ratio, minimum=2, neighbourhood=neighbourhood, phase=phase_param(params))


def _additive_layout(params: Mapping[str, Any]) -> PatternLayout:
    return PatternLayout(fraction_param(params, "pilot_ratio"), minimum=2, neighbourhood=neighbourhood_param(params),
                         phase=phase_param(params))


def _additive_budget(ratio: float, params: Mapping[str, Any]) -> dict[str, Any]:
    # Fig. 8: the budget is the total ratio; what lies above the pilot grid is the added fraction.
    if "pilot_ratio" not in params:
        raise ValueError("knn-additive needs params['pilot_ratio'] (the grid's xi0) beside a budget")
    return {**params, "extra_ratio": ratio - float(params["pilot_ratio"])}


@declares("knn", KnnOptions, pattern_kind="representatives", memory_model="knn", randomised=True,
          layout=knn_layout, label="This work (k-NN)",
          help="The paper's sampler (Alg. 1): pilot grid, gradient sampling, k-NN expansion.")
def knn_sampler(lidar: SimulatedLidar, options: KnnOptions, rng: RngLike) -> SamplerResult:
    """Alg. 1 with budget ``ratio`` (xi), pilot share ``alpha`` and the k-NN ``neighbourhood``."""
    eta = eta_for(options.alpha, options.k)
    return _sample_expanding(lidar, options, pilot_ratio=options.alpha * options.ratio,
                             count_of=lambda m: _count(eta * m, m), rng=rng, ratio_target=options.ratio,
                             info={"eta": eta})


@declares("knn-additive", KnnAdditiveOptions, pattern_kind="representatives", memory_model="knn", randomised=True,
          layout=_additive_layout, with_budget=_additive_budget, ratio_option="pilot_ratio", label="k-NN additive",
          help="Fig. 7-8: a grid at --ratio (xi0) plus --extra-ratio of N by k-NN expansion.")
def knn_additive_sampler(lidar: SimulatedLidar, options: KnnAdditiveOptions, rng: RngLike) -> SamplerResult:
    """Fig. 7-8: a grid at ``pilot_ratio`` plus ``extra_ratio`` of N placed by k-NN expansion."""
    representatives = options.extra_ratio * lidar.size / options.k
    return _sample_expanding(lidar, options, pilot_ratio=options.pilot_ratio,
                             count_of=lambda m: _count(representatives, m), rng=rng,
                             ratio_target=options.pilot_ratio + options.extra_ratio, info={})


def _count(expected: float, pilot_count: int) -> int:
    return int(min(max(math.floor(expected + 0.5), 0), pilot_count))


def _sample_expanding(lidar: SimulatedLidar, options: KnnOptions | KnnAdditiveOptions, *, pilot_ratio: float,
                      count_of: Callable[[int], int], rng: RngLike, ratio_target: float,
                      info: dict[str, Any]) -> SamplerResult:
    k, neighbourhood, draw, solver, iterations = (options.k, options.neighbourhood, options.draw, options.solver,
                                                  options.iterations)
    engine = resolve_engine(options.engine)
    seed = seed_from_rng(rng)
    height, width = lidar.shape
    lidar.reset_clock()
    rows, cols, pilot = grid_pattern(lidar.shape, pilot_ratio, minimum=2, phase=options.phase)
    count = count_of(pilot.size)
    # The frame's samples: the pilot and k neighbours of each representative drawn. The random
    # draw's count has mean ``count`` and a standard deviation below sqrt(count): room for four
    # of them, so that the record is allocated once (it grows if ever the draw exceeds that).
    lidar.reserve(pilot.size + k * (count + 4 * math.isqrt(count) + 1))
    x1 = lidar.measure(pilot, stage="pilot").reshape(rows.size, cols.size)
    refinement: dict[str, Any] = dict(count=count, neighbourhood=neighbourhood, draw=draw, seed=seed, solver=solver,
                                      iterations=iterations)
    measured = None
    if engine == "native":
        kernel = native_kernel()
        # The kernel measures S2 as it makes it (the sensor's checks, no array of positions in
        # between) and returns the bool bitmap, how much of S2 it measured, tau and its
        # iterations (sparsescan/_native.pyi).
        def refine_into(*sensor: Any) -> tuple[int, tuple[Any, ...]]:
            selected, n, tau, used = kernel.refine_knn(x1, rows, cols, height, width, into=sensor, **refinement)
            return int(n), (selected, tau, used)

        measured = lidar.measure_computed(refine_into, stage="refinement")
    if measured is not None:
        result = measured[1]
        assert isinstance(result, tuple)  # (selected, tau, iterations): the binding's own
        selected, tau, used = result
    else:
        # The numpy reference, or a sensor whose checks refuse S2 (measure says why).
        refine = kernel.refine_knn if engine == "native" else refine_knn
        selected, s2, tau, used = refine(x1, rows, cols, height, width, **refinement)
        lidar.measure(s2, stage="refinement")
    return SamplerResult(
        ratio_target, pattern_code=selected, params={"seed": seed},
        info={**info, "tau": float(tau), "tau_iterations": int(used), "engine": engine,
              "pilot_ratio": pilot_ratio, "representatives_target": count,
              "representatives_selected": int(np.count_nonzero(selected)), "grid_rows": int(rows.size),
              "grid_cols": int(cols.size)},
    )


__all__ = ["KnnAdditiveOptions", "KnnOptions", "knn_additive_sampler", "knn_layout", "knn_sampler"]
