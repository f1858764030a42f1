"""Samplers: each decides where the LiDAR measures and returns an Acquisition.

A sampler learns depth only through ``SimulatedLidar.measure``; the oracle [12] alone reads the
ground truth's gradient, and says so (``needs_ground_truth``). What the library knows of each
sampler is its entry in :mod:`sparsescan.sampling.registry`.
"""

from __future__ import annotations

from typing import Any

from .._validate import RngLike
from ..acquisition import Acquisition
from ..deprecation import rename_deprecated
from ..limits import check_memory
from ..scene import Scene
from ..sensor import SimulatedLidar
from .kernel.expand import expand_representatives
from .kernel.grid import grid_positions
from .kernel.pipeline import refine_knn
from .registry import SAMPLERS, Sampler, sampler
from .sampler import SamplerResult


def sampler_options(name: str) -> tuple[str, ...]:
    """The keyword options the named sampler takes (besides ``rng``, which every sampler takes).

    Parameters
    ----------
    name : str
        A registered sampler (``SAMPLERS``).

    Returns
    -------
    tuple of str
        The fields of its options record.

    Raises
    ------
    ValueError
        When ``name`` is not registered.
    """
    return sampler(name).options.field_names()


def sample(scene: Scene, method: str = "knn", *, rng: RngLike = None, **options: Any) -> Acquisition:
    """Sample ``scene`` with the sampler ``method``; ``options`` are its options (its record).

    >>> acq = sample(scene, "knn", ratio=0.2, k=4, neighbourhood="square", alpha=0.5, rng=1)

    This is the keyword way to sample, for people; a loop over frames checks its options once
    (``record = SAMPLERS[name].options_from(options)``) and calls ``SAMPLERS[name].run(lidar,
    record, rng)``, which this function also ends in.

    Parameters
    ----------
    scene : Scene
        The ground truth the simulated LiDAR measures.
    method : str
        A registered sampler (``SAMPLERS``): "grid", "random", "jittered", "oracle", "knn", ...
        (``sampler=`` is its deprecated name).
    rng : numpy.random.Generator, int or None
        The randomness (an int seed, a Generator, or None); every sampler takes it, one that
        draws nothing at random ignores it.
    **options
        The sampler's options: the fields of its record (``SAMPLERS[method].options``, and
        ``SAMPLERS[method].signature()``), e.g. ``ratio``, ``k``, ``neighbourhood``, ``alpha``.

    Returns
    -------
    Acquisition
        The measured positions and values, the sensor's stages and the pattern to store.

    Raises
    ------
    ValueError
        An unknown sampler or a bad option value (naming it).
    TypeError
        When ``scene`` is no Scene, or an option the sampler does not take is given.
    """
    if "sampler" in options:
        options = rename_deprecated(options, ("method",))
        method = options.pop("method")
    entry = SAMPLERS.get(method) if isinstance(method, str) else None
    if entry is None:
        raise ValueError(f"method must be one of {', '.join(SAMPLERS)}; got {method!r}")
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene (see sparsescan.load_scene); got {type(scene).__name__}")
    check_memory(*scene.shape, stage="sample", what=f"sampling {method}")
    return entry.run(SimulatedLidar(scene), entry.options_from(options), rng)


__all__ = ["SAMPLERS", "Sampler", "SamplerResult", "sample", "grid_positions", "expand_representatives",
           "refine_knn", "sampler", "sampler_options"]
