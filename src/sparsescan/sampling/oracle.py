"""Oracle random sampling [12] ("gradient-based sampling", Sec. II-B).

It reads the ground truth's gradient, which no real LiDAR has before measuring: the sensor hands
the truth over openly through ``SimulatedLidar.ground_truth_for_oracle`` and the sampler declares it with
``needs_ground_truth``. It is the upper reference the practical samplers are compared with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import RngLike, seed_from_rng
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import ENGINE, ITERATIONS, RATIO, SOLVER, check_record
from .engine import native_kernel, resolve_engine
from .kernel.draw import DRAWS, select_representatives
from .kernel.gradient import gradient_magnitude
from .kernel.pipeline import selection_count
from .knn import _renamed

needs_ground_truth = True


@dataclass(frozen=True)
class OracleOptions(OptionsRecord):
    """The options of the oracle sampler [12]; see :func:`sample_oracle`."""

    DEPRECATED = {"representatives": "draw"}
    ratio: float = option(**RATIO)
    draw: str = option("random", check="choice", choices=DRAWS,
                       help="Bernoulli draw, or the largest gradients (deterministic).")
    solver: str = option("exact", **SOLVER)
    iterations: int = option(64, **ITERATIONS)
    engine: str | None = option(None, **ENGINE)


def sample_oracle(lidar: SimulatedLidar, *, ratio: float, draw: str = "random",
                  solver: str = "exact", iterations: int = 64, rng: RngLike = None,
                  engine: str | None = None, **deprecated: Any) -> Acquisition:
    """p_j = min(tau a_j, 1) on the true gradient (eq. 5-8), drawn by Bernoulli (``"random"``)
    or as the floor(xi N + 0.5) largest gradients (``"deterministic"``). ``engine`` as for the
    k-NN sampler: the native kernel or the numpy reference, bit-identical. ``representatives=`` is
    the deprecated name of ``draw=``.

    Parameters
    ----------
    lidar : SimulatedLidar
        The sensor over the scene; the sampler learns depth only through it.
    ratio : float
        The budget xi in (0, 1).
    draw : {"random", "deterministic"}
        Bernoulli draw, or the floor(xi N + 0.5) largest gradients.
    solver : {"exact", "bisection", "fixed"}
        How tau of eq. 8 is solved.
    iterations : int
        Iteration cap of the tau solver (>= 1).
    rng : numpy.random.Generator, int or None
        The randomness (an int seed gives both engines the same draw).
    engine : {"native", "numpy"} or None
        The Rust kernel or the numpy reference (bit-identical); None: native when built.
    **deprecated
        representatives=, the old name of draw=.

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
        draw = _renamed(deprecated, allowed=("representatives",)).get("draw", draw)
    options = OracleOptions.from_options(
        {"ratio": ratio, "draw": draw, "solver": solver, "iterations": iterations, "engine": engine},
        owner="sample_oracle")
    return measure_oracle(lidar, options, rng)


def measure_oracle(lidar: SimulatedLidar, options: OracleOptions, rng: RngLike = None) -> Acquisition:
    """:func:`sample_oracle` with its options as a checked record (what the registry calls)."""
    options = check_record(options, OracleOptions)
    ratio, draw, solver, iterations = options.ratio, options.draw, options.solver, options.iterations
    engine = resolve_engine(options.engine)
    seed = seed_from_rng(rng)
    lidar.reset_clock()
    gradient = gradient_magnitude(lidar.ground_truth_for_oracle()).ravel()
    count = selection_count(ratio, lidar.size)
    select = select_representatives
    if engine == "native":
        select = native_kernel().select_representatives
    selected, tau, used = select(gradient, count, draw=draw, seed=seed, solver=solver,
                                 iterations=iterations)
    selected = np.asarray(selected, dtype=bool)
    indices = np.flatnonzero(selected)
    lidar.measure(indices, stage="refinement")
    return Acquisition.measured_by(
        lidar, sampler="oracle",
        ratio_target=ratio, pattern_kind="full",
        params={"ratio": ratio, "draw": draw, "solver": solver, "seed": seed},
        info={"tau": float(tau), "tau_iterations": int(used), "needs_ground_truth": True, "engine": engine},
    )
