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
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ._validate import RngLike, check_choice, check_fraction, make_rng
from .acquisition import Acquisition
from .metrics import field_score
from .scene import Scene, SceneGeometry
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
    input_scene = scene.restricted_to(visible, name=f"{scene.name}#input",
                                      metadata=dict(scene.metadata, original_valid=visible, heldout_share=heldout_share))
    return input_scene, heldout


#: What a completion does above each column's topmost return, where a camera sees and the LiDAR
#: does not: "extend" repeats the reconstruction at that return up to the image's top edge (a
#: column's topmost return is most often a wall, a trunk or a pole: upright, so of constant depth
#: up the column); "method" leaves it to the reconstructor's interpolant.
ABOVE_TOP = ("extend", "method")
#: Columns on each side whose topmost return the extension above the top starts from.
#: 15, as the half-width of Ku et al.'s 31 x 31 hole fill: on drive 0009's frames 8-10 the RMSE
#: of linear with the steps on was 3093 / 2690 / 2694 / 2697 mm with this set to 0 / 7 / 15 / 31
#: columns, 2728 with the steps off (0, the column's own topmost return alone, was worse than no
#: extension for every method: a far return under a nearer canopy); each by
#: ``python benchmarks/bench_completion.py --quick --methods linear,linear/raw`` with this edited.
TOP_REACH = 15


@dataclass(frozen=True, eq=False)
class ScanInput:
    """A scan made ready for a reconstructor: the input scene (hidden returns dropped), its
    acquisition (every return measured in one stage, "scan"), and how many returns the
    visibility step dropped."""

    scene: Scene
    acquisition: Acquisition
    hidden_returns: int

    def options_for(self, reconstructor: str, given: dict[str, Any]) -> dict[str, Any]:
        """The options ``reconstructor`` runs with on this scan: ``given`` over
        :data:`CAMERA_PLANE_DEFAULTS` on a camera-plane scan, ``given`` alone otherwise."""
        if self.scene.metadata.get("format") != "camera-plane":
            return dict(given)
        return {**CAMERA_PLANE_DEFAULTS.get(reconstructor, {}), **given}


#: What a reconstructor takes on a camera-plane scan (about 4.5 % of the pixels returned) where
#: the caller does not say. l1-tv2: its stopping test at tol = 2e-4 rather than its 5e-5 (tuned on
#: Middlebury's 10-20 % patterns) stops after 119-134 iterations instead of 648-731 on drive
#: 0009's frames 8 and 10 (272 / 227 ms instead of 936 / 896 ms, one core) at RMSE -1 %, MAE
#: +0.5 %; bench_completion.py gives the figures on every frame. l1-tv2-diag likewise: on frames
#: 8 and 9 (devkit scoring) a median of 144 iterations instead of 806 at RMSE 2566 / MAE 624 mm
#: against 2622 / 624, and 2622 / 622 after 20,000 iterations (``python
#: benchmarks/bench_completion.py --frames 8,9 --methods
#: l1-tv2-diag,l1-tv2-diag:tol=5e-5,l1-tv2-diag:tol=1e-7+max_iterations=20000 --repeats 1``): what the
#: later iterations still lower in the objective does not bring the map nearer the truth.
#: admm-wt / admm-wtct: started from the biharmonic fill (``warm_start``), the data split's
#: penalty mu 300x and the others 10x the toolbox's (the same problem; from a start through the
#: samples a stiff r = x keeps the iterate on them instead of [13]'s drift away and back), and
#: stopped after 12 / 4 iterations to fit 0.5 s a frame. On drive 0009's frames 8 and 9 this is
#: better in RMSE, MAE, iRMSE and iMAE than the toolbox's 400 iterations, and stops 40-42 / 44-47 %
#: above the objective of a long run (the admm module's docstring, "On a camera plane").
CAMERA_PLANE_DEFAULTS: dict[str, dict[str, Any]] = {
    "l1-tv2": {"tol": 2e-4},
    "l1-tv2-diag": {"tol": 2e-4},
    "admm-wt": {"warm_start": "biharmonic", "mu": 3.0, "gamma": 1.0, "rho1": 1e-2, "max_iterations": 12},
    "admm-wtct": {"warm_start": "biharmonic", "mu": 3.0, "gamma": 1.0, "rho1": 1e-2, "rho2": 1e-2,
                  "max_iterations": 4},
}


def prepare_scan(scene: Scene, *, visibility: bool | None = None, params: dict[str, Any] | None = None) -> ScanInput:
    """The scan of ``scene`` (its known pixels) as a reconstructor's input.

    Parameters
    ----------
    scene : Scene
        The scan.
    visibility : bool or None
        Drop the returns hidden behind a nearer surface in the camera's view
        (:func:`sparsescan.visibility.hidden_returns`); None: on for a camera-plane scene, off
        otherwise (a range image is the LiDAR's own view: nothing in it is hidden).
    params : dict, optional
        Recorded in the acquisition's ``params``.

    Returns
    -------
    ScanInput
        The input scene, its acquisition and the count of dropped returns.

    Raises
    ------
    ValueError
        When the visibility step would leave no return.
    """
    from .visibility import hidden_returns

    if visibility is None:
        visibility = scene.metadata.get("format") == "camera-plane"
    hidden_count = 0
    if visibility:
        # Under unknown="mask" the depth is NaN off the valid pixels already (Scene's invariant).
        original = scene.to_original(scene.depth)
        hidden = hidden_returns(original if scene.unknown_policy == "mask" else np.where(scene.valid, original, np.nan))
        hidden_count = int(np.count_nonzero(hidden))
    if hidden_count:
        if hidden_count == np.count_nonzero(scene.valid):
            raise ValueError("the visibility step hides every return; complete with visibility=False")
        visible = scene.valid & ~hidden
        scene = scene.restricted_to(visible, metadata=dict(scene.metadata, original_valid=visible))
    lidar = SimulatedLidar(scene)
    indices = np.flatnonzero(scene.valid.ravel())
    lidar.measure(indices, stage="scan")
    acquisition = Acquisition.measured_by(lidar, sampler="scan", ratio_target=indices.size / scene.size,
                                          pattern_kind="full", pattern_code=scene.valid.ravel().copy(),
                                          params=dict(params or {}, visibility=bool(visibility)))
    return ScanInput(scene=scene, acquisition=acquisition, hidden_returns=hidden_count)


def finish_scan(depth: NDArray[np.float64], scan: ScanInput, *, above_top: str | None = None) -> NDArray[np.float64]:
    """A reconstruction of a real scan made what the scan supports: clipped to the range of its
    returns (no interpolant's overshoot, no negative depth) and, above each column's topmost
    return, as ``above_top`` states.

    Parameters
    ----------
    depth : numpy.ndarray
        The reconstruction (H, W), normalised like the scene.
    scan : ScanInput
        What it was reconstructed from.
    above_top : str or None
        One of :data:`ABOVE_TOP`; None: "extend" on a camera plane, "method" otherwise.

    Returns
    -------
    numpy.ndarray
        The finished map (a new array).
    """
    scene = scan.scene
    if above_top is None:
        above_top = "extend" if scene.metadata.get("format") == "camera-plane" else "method"
    above_top = check_choice(above_top, name="above_top", choices=ABOVE_TOP)
    values = scan.acquisition.values[np.isfinite(scan.acquisition.values)]
    finished = np.clip(np.asarray(depth, dtype=np.float64), values.min(), values.max())
    if above_top == "extend":
        height, width = scene.shape
        # Each column's topmost return, from the returns' indices (O(returns), not a pass over
        # the image); height where a column has none.
        returns = scan.acquisition.indices[np.isfinite(scan.acquisition.values)]
        top = np.full(width, height, dtype=np.int64)
        np.minimum.at(top, returns % width, returns // width)
        # The highest return within TOP_REACH columns: a column whose own topmost return is far
        # (the background seen under a canopy) takes the extension from its neighbours' higher one.
        top = ndimage.minimum_filter1d(top, size=2 * TOP_REACH + 1, mode="nearest")
        top = np.where(top < height, top, 0)   # a column with no return within reach: nothing above
        # Only the rows above the lowest topmost return hold a pixel to extend.
        rows = int(top.max())
        above = np.arange(rows)[:, None] < top[None, :]
        np.copyto(finished[:rows], finished[top, np.arange(width)][None, :], where=above)
    return finished


def sparse_depth_scene(sparse_m: ArrayLike, *, color: ArrayLike | None = None, geometry: SceneGeometry | None = None,
                       name: str = "sparse depth") -> Scene:
    """The scene of a sparse depth map in metres (NaN or <= 0 = no return): normalised by its
    largest return (``unit_scale``), so that the reconstructors see depth in (0, 1].

    Parameters
    ----------
    sparse_m : array_like
        (H, W) depth in metres.
    color : array_like, optional
        The colour view, uint8 (H, W, 3).
    geometry : SceneGeometry, optional
        The way back to points (e.g. :func:`sparsescan.data.kitti_depth_png.intrinsics_geometry`).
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
    # Contiguous: a crop's strided view made every pass below slower than the copy costs.
    depth = np.ascontiguousarray(depth)
    if np.isinf(depth).any():
        raise ValueError("sparse_m must hold finite metres or NaN (no return); it holds inf")
    with np.errstate(invalid="ignore"):
        known = depth > 0   # NaN compares False; inf is refused above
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
    # Scene sets every pixel off ``valid`` to NaN itself: no masking here.
    return Scene(depth=depth / scale, valid=known, name=name, unit="m", unit_scale=scale,
                 color=color, geometry=geometry, metadata={"format": "camera-plane", "original_valid": valid,
                                        "fill_share": np.count_nonzero(known) / known.size})


def complete_depth(sparse_m: ArrayLike, *, reconstructor: str, color: ArrayLike | None = None,
                   visibility: bool = True, above_top: str = "extend",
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
    visibility : bool
        Drop the returns hidden behind a nearer surface first (:func:`prepare_scan`).
    above_top : str
        Above each column's topmost return: one of :data:`ABOVE_TOP` (:func:`finish_scan`).
    **options
        The reconstructor's keyword options (over :data:`CAMERA_PLANE_DEFAULTS`).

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

    above_top = check_choice(above_top, name="above_top", choices=ABOVE_TOP)
    scan = prepare_scan(sparse_depth_scene(sparse_m, color=color), visibility=bool(visibility))
    depth, info = reconstruct(scan.acquisition, method=reconstructor, **scan.options_for(reconstructor, options))
    return scan.scene.to_original(finish_scan(depth, scan, above_top=above_top)), info


def complete_heldout(scene: Scene, *, reconstructor: str, heldout_share: float = 0.2, rng: RngLike = 0,
                     visibility: bool | None = None, above_top: str | None = None,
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
    visibility : bool or None
        The visibility step of :func:`prepare_scan` (None: on for a camera plane).
    above_top : str or None
        As :func:`finish_scan` (None: "extend" on a camera plane).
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
    scan = prepare_scan(input_scene, visibility=visibility, params={"heldout_share": heldout_share})
    start = time.perf_counter()
    depth, info = reconstruct(scan.acquisition, method=reconstructor, **scan.options_for(reconstructor, options))
    wall = time.perf_counter() - start
    depth = finish_scan(depth, scan, above_top=above_top)
    record = {"scene": scene.name, "reconstructor": reconstructor, "heldout_share": heldout_share,
              "input_returns": int(scan.acquisition.indices.size), "hidden_returns": scan.hidden_returns,
              "heldout_returns": int(heldout.sum()),
              "reconstruct_s": wall, "iterations": info.iterations,
              **field_score(depth, scene.with_unknown_policy("mask"), mask=heldout), "depth": depth,
              "heldout": heldout}
    return record


__all__ = ["ABOVE_TOP", "CAMERA_PLANE_DEFAULTS", "ScanInput", "complete_depth", "complete_heldout", "finish_scan", "prepare_scan",
           "sparse_depth_scene", "split_heldout"]
