"""Uniform random sampling: Bernoulli(xi) per pixel, or exactly round(xi N) pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import RngLike, make_rng
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import RATIO
from .kernel.pipeline import selection_count
from .sampler import SamplerResult, declares

RANDOM_MODES = ("bernoulli", "exact")


@dataclass(frozen=True)
class RandomOptions(OptionsRecord):
    """The options of uniform random sampling (:data:`random_sampler`)."""

    ratio: float = option(**RATIO)
    mode: str = option("bernoulli", check="choice", choices=RANDOM_MODES,
                       help="Bernoulli(xi) per pixel, or exactly round(xi N) pixels.")


@declares("random", RandomOptions, pattern_kind="full", memory_model="irregular", randomised=True, label="Random",
          help="Uniform random sampling; the N-bit map of eq. 15.")
def random_sampler(lidar: SimulatedLidar, options: RandomOptions, rng: RngLike) -> SamplerResult:
    """Each pixel with probability ``ratio`` (``mode="bernoulli"``, eq. 2 with p_i = xi), or a
    uniformly chosen set of exactly floor(xi N + 0.5) pixels (``mode="exact"``). The pattern is
    irregular, so it costs the N-bit map of eq. 15."""
    ratio = options.ratio
    gen = make_rng(rng)
    lidar.reset_clock()
    if options.mode == "bernoulli":
        indices = np.flatnonzero(gen.random(lidar.size) < ratio)
    else:
        indices = np.sort(gen.choice(lidar.size, size=selection_count(ratio, lidar.size), replace=False))
    lidar.measure(indices, stage="pilot")
    return SamplerResult(ratio)


__all__ = ["RANDOM_MODES", "RandomOptions", "random_sampler"]
