"""Depth completion of a real scan, scored on held-out returns.

The scan itself is the input: a seeded random share of its returns (the scene's known pixels) is
withheld -- the sensor never reports those pixels, so no reconstructor sees them -- the rest is
measured in one stage ("scan"), the named reconstructor fills the dense map, and the field
metrics (:func:`sparsescan.metrics.field_score`) are taken on the held-out returns only.

This sits above ``reconstruct`` (it calls it) and below the CLI and experiments.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from ._validate import RngLike, check_fraction, make_rng
from .acquisition import Acquisition
from .metrics import field_score
from .scene import Scene
from .sensor import SimulatedLidar

logger = logging.getLogger(__name__)


def split_heldout(scene: Scene, *, heldout_share: float, rng: RngLike = None) -> tuple[Scene, np.typing.NDArray[np.bool_]]:
    """The input scene (held-out returns unknown) and the held-out mask: floor(share x returns
    + 0.5) of the scene's known pixels, drawn uniformly without replacement; at least one return
    stays on each side.

    Parameters
    ----------
    scene : Scene
        The scan (its known pixels are the returns).
    heldout_share : float
        The share of the returns held out, in (0, 1).
    rng : numpy.random.Generator, int or None
        The randomness of the draw.

    Returns
    -------
    input_scene : Scene
        The scene with the held-out returns unknown.
    heldout : numpy.ndarray
        bool (H, W): the held-out returns.

    Raises
    ------
    TypeError
        When ``scene`` is no Scene.
    ValueError
        When either side would be empty.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
    heldout_share = check_fraction(heldout_share, name="heldout_share")
    # The scan's returns: under unknown="zero" the no-return pixels are "valid" zeros, not returns.
    returned = np.asarray(scene.metadata.get("original_valid", scene.valid), dtype=bool) & scene.valid
    returns = np.flatnonzero(returned.ravel())
    count = int(np.floor(heldout_share * returns.size + 0.5))
    if count < 1 or count >= returns.size:
        raise ValueError(f"heldout_share={heldout_share:g} of {returns.size} returns leaves "
                         f"{count} held out and {returns.size - count} as input; each side needs at least one")
    heldout = np.zeros(scene.size, dtype=bool)
    heldout[make_rng(rng).choice(returns, size=count, replace=False)] = True
    heldout = heldout.reshape(scene.shape)
    visible = returned & ~heldout
    # Only known pixels feed the input; the unknown policy of the source does not apply here.
    input_scene = Scene(depth=np.where(visible, scene.depth, np.nan), valid=visible, name=f"{scene.name}#input",
                        unit=scene.unit, unit_scale=scene.unit_scale, unit_offset=scene.unit_offset,
                        color=scene.color, geometry=scene.geometry,
                        metadata=dict(scene.metadata, original_valid=visible, heldout_share=heldout_share))
    return input_scene, heldout


def complete_heldout(scene: Scene, *, reconstructor: str, heldout_share: float = 0.2, rng: RngLike = 0,
                     **options: Any) -> dict[str, Any]:
    """Complete ``scene``'s scan from (1 - heldout_share) of its returns with ``reconstructor`` (a
    name of :func:`sparsescan.reconstruct.reconstruct`, ``options`` its keyword options) and score
    it on the held-out returns. Returns the field metrics, PSNR, the counts, the times and, under
    ``"depth"``, the dense estimate (normalised) and ``"heldout"``, the held-out mask.

    Parameters
    ----------
    scene : Scene
        The scan, in metres.
    reconstructor : str
        A reconstruction method (``sparsescan.reconstruct.METHODS``).
    heldout_share : float
        The share of the returns held out for scoring, in (0, 1).
    rng : numpy.random.Generator, int or None
        The randomness of the held-out draw.
    **options
        The reconstructor's keyword options.

    Returns
    -------
    dict
        The record described above.
    """
    from .reconstruct import reconstruct

    input_scene, heldout = split_heldout(scene, heldout_share=heldout_share, rng=rng)
    logger.info("%s: %d returns as input, %d held out for scoring", scene.name, int(input_scene.valid.sum()),
                int(heldout.sum()))
    lidar = SimulatedLidar(input_scene)
    indices = np.flatnonzero(input_scene.valid.ravel())
    lidar.measure(indices, stage="scan")
    acquisition = Acquisition.measured_by(lidar, sampler="scan", ratio_target=indices.size / scene.size, pattern_kind="full",
                              pattern_code=input_scene.valid.ravel().copy(), params={"heldout_share": heldout_share})
    start = time.perf_counter()
    depth, info = reconstruct(acquisition, method=reconstructor, **options)
    wall = time.perf_counter() - start
    record = {"scene": scene.name, "reconstructor": reconstructor, "heldout_share": heldout_share,
              "input_returns": int(indices.size), "heldout_returns": int(heldout.sum()),
              "reconstruct_s": wall, "iterations": info.iterations,
              **field_score(depth, scene.with_unknown_policy("mask"), mask=heldout), "depth": depth,
              "heldout": heldout}
    return record


__all__ = ["complete_heldout", "split_heldout"]
