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
measures S2. ``KnnOptions`` and ``KnnAdditiveOptions`` are the samplers' options records (the
registry's); ``measure_knn`` and ``measure_knn_additive`` sample with a checked record, and
``sample_knn`` and ``sample_knn_additive`` are the same with keyword options, checked into the
record first, so every option is checked once. The refinement itself lives in
:mod:`sparsescan.sampling.kernel` (``pipeline.py``: ``refine_knn``; ``expand.py``: the
neighbourhoods of Fig. 3 and their reading; the arithmetic is docs/kernel.md).
``engine="numpy"`` runs that numpy reference, ``engine="native"`` the Rust kernel (bit-identical
for the same seed); :mod:`sparsescan.sampling.engine` chooses between them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import RngLike, seed_from_rng
from ..acquisition import Acquisition
from ..options import DEPRECATED_NAMES, OptionsRecord, option, rename_deprecated
from ..sensor import SimulatedLidar
from .declarations import (ALPHA, DRAW, ENGINE, ITERATIONS, K, NEIGHBOURHOOD, PHASE, RATIO, SOLVER,
                           NeighbourhoodChecks, check_record)
from .engine import native_kernel, resolve_engine
from .grid import phase_params
from .kernel.grid import grid_pattern
from .kernel.pipeline import eta_for, refine_knn


@dataclass(frozen=True)
class KnnOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the k-NN sampler (Alg. 1); see :func:`sample_knn`."""

    DEPRECATED = {"shape": "neighbourhood", "representatives": "draw"}
    ratio: float = option(**RATIO)
    k: int = option(4, **K)
    neighbourhood: str | None = option(None, **NEIGHBOURHOOD)
    alpha: float = option(0.5, **ALPHA)
    draw: str = option("random", **DRAW)
    solver: str = option("exact", **SOLVER)
    iterations: int = option(64, **ITERATIONS)
    engine: str | None = option(None, **ENGINE)
    phase: str = option("centred", **PHASE)


@dataclass(frozen=True)
class KnnAdditiveOptions(NeighbourhoodChecks, OptionsRecord):
    """The options of the additive k-NN sampler (Fig. 7-8); see :func:`sample_knn_additive`."""

    DEPRECATED = {"shape": "neighbourhood", "representatives": "draw"}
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


def sample_knn(lidar: SimulatedLidar, *, ratio: float, k: int = 4, neighbourhood: str | None = None,
               alpha: float = 0.5, draw: str = "random", solver: str = "exact",
               iterations: int = 64, rng: RngLike = None, engine: str | None = None,
               phase: str = "centred", **deprecated: Any) -> Acquisition:
    """Alg. 1 with budget ``ratio`` (xi), pilot share ``alpha`` and the k-NN ``neighbourhood``.

    ``shape=`` and ``representatives=`` are the deprecated names of ``neighbourhood=`` and ``draw=``.

    Parameters
    ----------
    lidar : SimulatedLidar
        The sensor over the scene; the sampler learns depth only through it.
    ratio : float
        The budget xi in (0, 1): the share of the pixels measured.
    k : {4, 8}
        Neighbours each representative expands to.
    neighbourhood : {"square", "diamond", "8nn"} or None
        The k-NN neighbourhood of Fig. 3; None: square for k=4, 8nn for k=8.
    alpha : float
        The pilot share of the budget (eq. 25), in (0, 1) with eta <= 1 (eq. 29).
    draw : {"random", "deterministic"}
        Bernoulli draw of the representatives, or the largest gradients.
    solver : {"exact", "bisection", "fixed"}
        How tau of eq. 8 is solved.
    iterations : int
        Iteration cap of the tau solver (>= 1).
    rng : numpy.random.Generator, int or None
        The randomness (an int seed gives both engines the same draw).
    engine : {"native", "numpy"} or None
        The Rust kernel or the numpy reference (bit-identical); None: native when built.
    phase : {"centred", "origin"}
        Phase of the pilot grid: Sec. IV-C's centred start, or the first pixel (Table V's grid).
    **deprecated
        shape= and representatives=, the old names of neighbourhood= and draw=.

    Returns
    -------
    Acquisition
        The measured positions and values, the stages and the pattern code.

    Raises
    ------
    ValueError
        A value outside what is allowed (naming the parameter), e.g. an infeasible alpha.
    TypeError
        An unknown keyword.
    """
    if deprecated:
        renamed = _renamed(deprecated)
        neighbourhood, draw = renamed.get("neighbourhood", neighbourhood), renamed.get("draw", draw)
    options = KnnOptions.from_options(
        {"ratio": ratio, "k": k, "neighbourhood": neighbourhood, "alpha": alpha, "draw": draw, "solver": solver,
         "iterations": iterations, "engine": engine, "phase": phase}, owner="sample_knn")
    return measure_knn(lidar, options, rng)


def measure_knn(lidar: SimulatedLidar, options: KnnOptions, rng: RngLike = None) -> Acquisition:
    """:func:`sample_knn` with its options as a checked record (what the registry calls)."""
    options = check_record(options, KnnOptions)
    eta = eta_for(options.alpha, options.k)
    return _sample_expanding(
        lidar, options, pilot_ratio=options.alpha * options.ratio, count_of=lambda m: _count(eta * m, m), rng=rng,
        sampler="knn", ratio_target=options.ratio,
        params={"ratio": options.ratio, "k": options.k, "neighbourhood": options.neighbourhood,
                "alpha": options.alpha, **phase_params(options.phase)},
        info={"eta": eta},
    )


def sample_knn_additive(lidar: SimulatedLidar, *, pilot_ratio: float, extra_ratio: float, k: int = 4,
                        neighbourhood: str | None = None, draw: str = "random",
                        solver: str = "exact", iterations: int = 64, rng: RngLike = None,
                        engine: str | None = None, phase: str = "centred", **deprecated: Any) -> Acquisition:
    """Fig. 7-8: a grid at ``pilot_ratio`` plus ``extra_ratio`` of N placed by k-NN expansion.

    Parameters
    ----------
    lidar : SimulatedLidar
        The sensor over the scene; the sampler learns depth only through it.
    pilot_ratio : float
        Ratio xi0 of the pilot grid, in (0, 1).
    extra_ratio : float
        Fraction of N added by k-NN expansion, in (0, 1), at most k * pilot_ratio.
    k : {4, 8}
        Neighbours each representative expands to.
    neighbourhood : {"square", "diamond", "8nn"} or None
        The k-NN neighbourhood of Fig. 3; None: square for k=4, 8nn for k=8.
    draw : {"random", "deterministic"}
        Bernoulli draw of the representatives, or the largest gradients.
    solver : {"exact", "bisection", "fixed"}
        How tau of eq. 8 is solved.
    iterations : int
        Iteration cap of the tau solver (>= 1).
    rng : numpy.random.Generator, int or None
        The randomness (an int seed gives both engines the same draw).
    engine : {"native", "numpy"} or None
        The Rust kernel or the numpy reference (bit-identical); None: native when built.
    phase : {"centred", "origin"}
        Phase of the pilot grid: Sec. IV-C's centred start, or the first pixel (Table V's grid).
    **deprecated
        shape= and representatives=, the old names of neighbourhood= and draw=.

    Returns
    -------
    Acquisition
        The measured positions and values, the stages and the pattern code.

    Raises
    ------
    ValueError
        A value outside what is allowed (naming the parameter).
    TypeError
        An unknown keyword.
    """
    if deprecated:
        renamed = _renamed(deprecated)
        neighbourhood, draw = renamed.get("neighbourhood", neighbourhood), renamed.get("draw", draw)
    options = KnnAdditiveOptions.from_options(
        {"pilot_ratio": pilot_ratio, "extra_ratio": extra_ratio, "k": k, "neighbourhood": neighbourhood,
         "draw": draw, "solver": solver, "iterations": iterations, "engine": engine, "phase": phase},
        owner="sample_knn_additive")
    return measure_knn_additive(lidar, options, rng)


def measure_knn_additive(lidar: SimulatedLidar, options: KnnAdditiveOptions, rng: RngLike = None) -> Acquisition:
    """:func:`sample_knn_additive` with its options as a checked record (what the registry calls)."""
    options = check_record(options, KnnAdditiveOptions)
    representatives = options.extra_ratio * lidar.size / options.k
    return _sample_expanding(
        lidar, options, pilot_ratio=options.pilot_ratio, count_of=lambda m: _count(representatives, m), rng=rng,
        sampler="knn-additive", ratio_target=options.pilot_ratio + options.extra_ratio,
        params={"pilot_ratio": options.pilot_ratio, "extra_ratio": options.extra_ratio, "k": options.k,
                "neighbourhood": options.neighbourhood, **phase_params(options.phase)},
        info={},
    )


def _renamed(deprecated: Mapping[str, Any], *,
             allowed: tuple[str, ...] = ("shape", "representatives")) -> dict[str, Any]:
    """The deprecated keywords (``shape=``, ``representatives=``) under their new names."""
    unknown = sorted(set(deprecated) - set(allowed))
    if unknown:
        raise TypeError(f"unexpected keyword argument(s) {', '.join(unknown)}")
    return rename_deprecated(deprecated, DEPRECATED_NAMES)


def _count(expected: float, pilot_count: int) -> int:
    return int(min(max(math.floor(expected + 0.5), 0), pilot_count))


def _sample_expanding(lidar: SimulatedLidar, options: KnnOptions | KnnAdditiveOptions, *, pilot_ratio: float,
                      count_of: Callable[[int], int], rng: RngLike, sampler: str, ratio_target: float,
                      params: dict[str, Any], info: dict[str, Any]) -> Acquisition:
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
    if engine == "native":
        # The binding returns a bool bitmap and int64 indices (sparsescan/_native.pyi).
        selected, s2, tau, used = native_kernel().refine_knn(
            x1, rows, cols, height, width, count=count, neighbourhood=neighbourhood,
            draw=draw, seed=seed, solver=solver, iterations=iterations)
    else:
        selected, s2, tau, used = refine_knn(
            x1, rows, cols, height, width, count=count, neighbourhood=neighbourhood, draw=draw,
            seed=seed, solver=solver, iterations=iterations)
    lidar.measure(s2, stage="refinement")
    return Acquisition.measured_by(
        lidar, sampler=sampler,
        ratio_target=ratio_target, pattern_kind="representatives", pattern_code=selected,
        params={**params, "draw": draw, "solver": solver, "seed": seed},
        info={**info, "tau": float(tau), "tau_iterations": int(used), "engine": engine,
              "pilot_ratio": pilot_ratio, "representatives_target": count,
              "representatives_selected": int(np.count_nonzero(selected)), "grid_rows": int(rows.size),
              "grid_cols": int(cols.size)},
    )
