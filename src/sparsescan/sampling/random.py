"""Uniform random sampling: Bernoulli(xi) per pixel, or exactly round(xi N) pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import RngLike, make_rng
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import RATIO, check_record
from .kernel.pipeline import selection_count

RANDOM_MODES = ("bernoulli", "exact")


@dataclass(frozen=True)
class RandomOptions(OptionsRecord):
    """The options of uniform random sampling; see :func:`sample_random`."""

    ratio: float = option(**RATIO)
    mode: str = option("bernoulli", check="choice", choices=RANDOM_MODES,
                       help="Bernoulli(xi) per pixel, or exactly round(xi N) pixels.")


def sample_random(lidar: SimulatedLidar, *, ratio: float, mode: str = "bernoulli",
                  rng: RngLike = None) -> Acquisition:
    """Each pixel with probability ``ratio`` (``mode="bernoulli"``, eq. 2 with p_i = xi), or a
    uniformly chosen set of exactly floor(xi N + 0.5) pixels (``mode="exact"``). The pattern is
    irregular, so it costs the N-bit map of eq. 15.

    Parameters
    ----------
    lidar : SimulatedLidar
        The sensor over the scene; the sampler learns depth only through it.
    ratio : float
        The budget xi in (0, 1).
    mode : {"bernoulli", "exact"}
        Bernoulli(xi) per pixel, or exactly floor(xi N + 0.5) pixels.
    rng : numpy.random.Generator, int or None
        The randomness (an int seed gives both engines the same draw).

    Returns
    -------
    Acquisition
        The measured positions and values, the stages and the pattern code.
    """
    return measure_random(lidar, RandomOptions.from_options({"ratio": ratio, "mode": mode}, owner="sample_random"),
                          rng)


def measure_random(lidar: SimulatedLidar, options: RandomOptions, rng: RngLike = None) -> Acquisition:
    """:func:`sample_random` with its options as a checked record (what the registry calls)."""
    options = check_record(options, RandomOptions)
    ratio, mode = options.ratio, options.mode
    gen = make_rng(rng)
    lidar.reset_clock()
    if mode == "bernoulli":
        indices = np.flatnonzero(gen.random(lidar.size) < ratio)
    else:
        indices = np.sort(gen.choice(lidar.size, size=selection_count(ratio, lidar.size), replace=False))
    lidar.measure(indices, stage="pilot")
    return Acquisition.measured_by(
        lidar, sampler="random",
        ratio_target=ratio, pattern_kind="full", params={"ratio": ratio, "mode": mode},
    )
