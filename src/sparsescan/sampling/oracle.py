"""Oracle random sampling [12] ("gradient-based sampling", Sec. II-B).

It reads the ground truth's gradient, which no real LiDAR has before measuring: the sensor hands
the truth over openly through ``SimulatedLidar.ground_truth_for_oracle`` and the sampler declares it with
``needs_ground_truth`` in its entry. It is the upper reference the practical samplers are compared with.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from .._validate import RngLike, seed_from_rng
from ..engine import native_kernel, resolve_engine
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import ENGINE, ITERATIONS, RATIO, SOLVER
from .kernel.draw import DRAWS, select_representatives
from .kernel.gradient import gradient_magnitude
from .kernel.pipeline import selection_count
from .sampler import SamplerResult, declares


@dataclass(frozen=True)
class OracleOptions(OptionsRecord):
    """The options of the oracle sampler [12] (:data:`oracle_sampler`)."""

    ratio: float = option(**RATIO)
    draw: str = option("random", check="choice", choices=DRAWS,
                       help="Bernoulli draw, or the largest gradients (deterministic).")
    solver: str = option("exact", **SOLVER)
    iterations: int = option(64, **ITERATIONS)
    engine: str | None = option(None, **ENGINE)


@declares("oracle", OracleOptions, pattern_kind="full", memory_model="irregular", randomised=True,
          label="[12] oracle", needs_ground_truth=True,
          help="Gradient sampling on the true gradient [12]: the upper reference, not a real LiDAR's.")
def oracle_sampler(lidar: SimulatedLidar, options: OracleOptions, rng: RngLike) -> SamplerResult:
    """p_j = min(tau a_j, 1) on the true gradient (eq. 5-8), drawn by Bernoulli (``"random"``)
    or as the floor(xi N + 0.5) largest gradients (``"deterministic"``); ``engine`` as for the
    k-NN sampler: the native kernel or the numpy reference, bit-identical."""
    ratio, draw, solver, iterations = options.ratio, options.draw, options.solver, options.iterations
    engine = resolve_engine(options.engine)
    seed = seed_from_rng(rng)
    lidar.reset_clock()
    gradient = gradient_magnitude(lidar.ground_truth_for_oracle()).ravel()
    count = selection_count(ratio, lidar.size)
    select = native_kernel().select_representatives if engine == "native" else select_representatives
    selected, tau, used = select(gradient, count, draw=draw, seed=seed, solver=solver, iterations=iterations)
    indices = np.flatnonzero(np.asarray(selected, dtype=bool))
    lidar.measure(indices, stage="refinement")
    return SamplerResult(ratio, params={"seed": seed},
                         info={"tau": float(tau), "tau_iterations": int(used), "needs_ground_truth": True,
                               "engine": engine})


__all__ = ["OracleOptions", "oracle_sampler"]
