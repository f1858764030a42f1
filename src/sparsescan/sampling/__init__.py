"""Samplers: each decides where the LiDAR measures and returns an Acquisition.

A sampler learns depth only through ``SimulatedLidar.measure``; the oracle [12] alone reads the
ground truth's gradient, and says so (``needs_ground_truth``). What the library knows of each
sampler is its entry in :mod:`sparsescan.sampling.registry`.
"""

from __future__ import annotations

from typing import Any

from .._validate import RngLike
from ..acquisition import Acquisition
from ..limits import check_memory
from ..scene import Scene
from ..sensor import SimulatedLidar
from .grid import sample_grid
from .kernel.expand import expand_representatives
from .kernel.grid import grid_positions
from .kernel.pipeline import refine_knn
from .knn import sample_knn, sample_knn_additive
from .oracle import sample_oracle
from .random import sample_random
from .registry import SAMPLERS, Sampler, sampler
from .streaming import sample_knn_streaming


def sampler_options(name: str) -> tuple[str, ...]:
    """The keyword options the named sampler takes (besides ``rng``).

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


def sample(scene: Scene, *, sampler: str = "knn", rng: RngLike = None, **options: Any) -> Acquisition:
    """Sample ``scene`` with the named sampler; ``options`` are its options (its registry record).

    >>> acq = sample(scene, sampler="knn", ratio=0.2, k=4, neighbourhood="square", alpha=0.5, rng=1)

    Parameters
    ----------
    scene : Scene
        The ground truth the simulated LiDAR measures.
    sampler : str
        A registered sampler (``SAMPLERS``): "grid", "random", "jittered", "oracle", "knn", ...
    rng : numpy.random.Generator, int or None
        The randomness of samplers that draw at random (an int seed, a Generator, or None).
    **options
        The sampler's options (its record in :mod:`sparsescan.sampling.registry`), e.g.
        ``ratio``, ``k``, ``neighbourhood``, ``alpha``.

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
    entry = SAMPLERS.get(sampler) if isinstance(sampler, str) else None
    if entry is None:
        raise ValueError(f"sampler must be one of {', '.join(SAMPLERS)}; got {sampler!r}")
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene (see sparsescan.load_scene); got {type(scene).__name__}")
    check_memory(*scene.shape, stage="sample", what=f"sampling {sampler}")
    return entry.run(SimulatedLidar(scene), entry.options_from(options), rng)


__all__ = ["SAMPLERS", "Sampler", "sample", "sample_grid", "sample_random", "sample_oracle", "sample_knn",
           "sample_knn_additive", "sample_knn_streaming", "grid_positions", "expand_representatives",
           "refine_knn", "sampler", "sampler_options"]
