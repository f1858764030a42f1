"""Depth completion of a real scan: a sparse depth map in metres completed by a named
reconstructor (:func:`complete_depth`, the KITTI depth-completion task), and the same scored on
held-out returns (:func:`complete_heldout`).

For held-out scoring the scan itself is the input: a seeded random share of its returns (the scene's known pixels) is
withheld -- the sensor never reports those pixels, so no reconstructor sees them -- the rest is
measured in one stage ("scan"), the named reconstructor fills the dense map, and the field
metrics (:func:`sparsescan.metrics.field_score`) are taken on the held-out returns only.

This sits above ``reconstruct`` (it calls it) and below the CLI and experiments.
"""

from __future__ import annotations

import logging
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import RngLike, check_fraction, make_rng
from .acquisition import Acquisition
from .metrics import field_score
from .scene import Scene
from .sensor import SimulatedLidar

if TYPE_CHECKING:
    from .reconstruct.result import ReconstructionInfo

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


def scan_acquisition(scene: Scene, params: dict[str, Any]) -> Acquisition:
    """Every known pixel of ``scene`` measured in one stage ("scan"), as the sensor records it."""
    lidar = SimulatedLidar(scene)
    indices = np.flatnonzero(scene.valid.ravel())
    lidar.measure(indices, stage="scan")
    return Acquisition.measured_by(lidar, sampler="scan", ratio_target=indices.size / scene.size, pattern_kind="full",
                                   pattern_code=scene.valid.ravel().copy(), params=params)


def sparse_depth_scene(sparse_m: ArrayLike, *, color: ArrayLike | None = None, name: str = "sparse depth") -> Scene:
    """The scene of a sparse depth map in metres (NaN or <= 0 = no return): normalised by its
    largest return (``unit_scale``), so that the reconstructors see depth in (0, 1].

    Parameters
    ----------
    sparse_m : array_like
        (H, W) depth in metres.
    color : array_like, optional
        The colour view, uint8 (H, W, 3).
    name : str
        The scene's name.

    Returns
    -------
    Scene
        Known where a return is; the format is "camera-plane" (a projected scan).

    Raises
    ------
    ValueError
        When ``sparse_m`` is not 2-D, has no return, or holds inf; or ``color`` does not fit.
    """
    depth = np.asarray(sparse_m, dtype=np.float64)
    if depth.ndim != 2 or depth.size == 0:
        raise ValueError(f"sparse_m must be a non-empty 2-D depth map (H, W); got shape {depth.shape}")
    if np.isinf(depth).any():
        raise ValueError("sparse_m must hold finite metres or NaN (no return); it holds inf")
    with np.errstate(invalid="ignore"):
        known = np.isfinite(depth) & (depth > 0)
    if not known.any():
        raise ValueError("sparse_m has no return (no finite depth > 0): nothing to complete")
    if color is not None:
        color = np.asarray(color)
        if color.dtype != np.uint8 or color.shape != (*depth.shape, 3):
            raise ValueError(f"color must be uint8 (H, W, 3) of the depth map's size {depth.shape}; "
                             f"got {color.dtype} {color.shape}")
    scale = float(depth[known].max())
    valid = known.copy()
    valid.setflags(write=False)
    return Scene(depth=np.where(known, depth / scale, np.nan), valid=known, name=name, unit="m", unit_scale=scale,
                 color=color, metadata={"format": "camera-plane", "original_valid": valid,
                                        "fill_share": float(known.mean())})


def complete_depth(sparse_m: ArrayLike, *, reconstructor: str, color: ArrayLike | None = None,
                   **options: Any) -> tuple[NDArray[np.float64], ReconstructionInfo]:
    """Complete a sparse depth map in metres with ``reconstructor`` (KITTI's depth completion).

    Parameters
    ----------
    sparse_m : array_like
        (H, W) depth in metres; NaN or <= 0 = no return (a ``velodyne_raw`` map).
    reconstructor : str
        A reconstruction method (``sparsescan.reconstruct.METHODS``).
    color : array_like, optional
        The colour view, uint8 (H, W, 3), for methods that use one.
    **options
        The reconstructor's keyword options.

    Returns
    -------
    depth_m : numpy.ndarray
        float64 (H, W) dense depth in metres.
    info : ReconstructionInfo
        The reconstructor's record (``wall_s`` its time).

    Raises
    ------
    ValueError
        As :func:`sparse_depth_scene`, or an option the reconstructor refuses.
    """
    from .reconstruct import reconstruct

    scene = sparse_depth_scene(sparse_m, color=color)
    depth, info = reconstruct(scan_acquisition(scene, {}), method=reconstructor, **options)
    return scene.to_original(depth), info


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
    acquisition = scan_acquisition(input_scene, {"heldout_share": heldout_share})
    indices = acquisition.indices
    start = time.perf_counter()
    depth, info = reconstruct(acquisition, method=reconstructor, **options)
    wall = time.perf_counter() - start
    record = {"scene": scene.name, "reconstructor": reconstructor, "heldout_share": heldout_share,
              "input_returns": int(indices.size), "heldout_returns": int(heldout.sum()),
              "reconstruct_s": wall, "iterations": info.iterations,
              **field_score(depth, scene.with_unknown_policy("mask"), mask=heldout), "depth": depth,
              "heldout": heldout}
    return record


__all__ = ["complete_depth", "complete_heldout", "scan_acquisition", "sparse_depth_scene", "split_heldout"]
