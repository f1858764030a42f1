"""Ku, Harakeh and Waslander's classical depth completion ("In Defense of Classical Image
Processing: Fast Depth Completion on the CPU", CRV 2018): the field's reference baseline for a
projected LiDAR scan, implemented here from the paper's description with scipy.ndimage.

The steps, on the sparse map (empty = 0):

1. **Inversion**: a return z becomes ``D_max - z`` (the paper: 100 m for KITTI's 80 m range;
   here ``D_max = 1.25 x`` the farthest return, the same ratio on any scale; for samples with
   depth below 0 a quarter of their span above the farthest), so that a dilation (a maximum)
   keeps the *nearer* surface where two meet, and empty stays 0;
2. **dilation** with a 5 x 5 diamond;
3. **small hole closure**: a morphological closing with a full 5 x 5 kernel;
4. **small hole fill**: empty pixels take a full 7 x 7 dilation;
5. **extension to the top**: above each column's topmost value, the column takes that value
   (``extrapolate``; the paper's setting);
6. **large hole fill**: empty pixels take a full 31 x 31 dilation;
7. **blurs**: a 5 x 5 median blur, then a 5 x 5 Gaussian blur (sigma 1.1, OpenCV's for that
   size), each written back on the filled pixels only (``blur="median-gaussian"``, the paper's);
8. inversion back.

``blur="gaussian"`` skips the median (the dearest step) and applies the Gaussian once to the
result instead: on the shared drive's frames 5-14 (semi-dense ground truth, devkit scoring) RMSE
2627 / MAE 632 mm against the paper's setting's 2731 / 645 mm, in 0.31x its time in numpy (an
earlier run) and 0.05x in the kernel (``python benchmarks/bench_completion.py --repeats 3``; the
README has the run).
``"none"`` skips both.

``surfaces="near-far"`` runs steps 1-6 twice, once as above (the nearer surface wins where two
meet) and once on depth itself (the farther wins), and blends the two fills before the blur: where
they differ by more than a tenth of the nearer (a depth edge) and a return the nearer fill covered
(its depth closer to the farther fill than to the nearer at its own pixel) lies within 7 x 7,
the nearer (the edge is resolved by samples on both sides, and the paper's choice is right);
their mean elsewhere (on a plane the two bracket the surface; at an edge with no covered return
near, both are extrapolations and the mean halves the larger miss). Its Gaussian (5 x 5) has
sigma 1.4. On the shared drive's frames 5-14 with ``blur="gaussian"`` (the rule and its
constants were chosen on these frames): RMSE 2447 / MAE 594 mm against the paper's setting's
2731 / 645 (0.90x / 0.92x), in 0.12x its time (11.7 ms a frame at load 5.9-7.1). The kernel runs
it whole (``morphological_fill(..., near_far=True)``), the two fills side by side
(``python benchmarks/bench_completion.py --repeats 3``; the README has the run).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .._validate import check_choice
from ..acquisition import Acquisition
from ..engine import ENGINES, native_function, resolve_engine
from ..options import OptionsRecord, option
from .interpolate import returned_samples
from .reconstructor import Reconstructor
from .result import Callback, ReconstructionInfo

_native_fill: Callable[..., np.ndarray] | None
try:  # the Rust kernel's core; a kernel built before it has none, and numpy runs
    _native_fill = native_function("morphological_fill")
except AttributeError:
    _native_fill = None

#: Blur of step 7: the paper's median + Gaussian on the filled pixels, one Gaussian of the result, or none.
BLURS = ("median-gaussian", "gaussian", "none")
#: D_max over the farthest return (the paper: 100 m over KITTI's 80 m).
INVERSION_HEADROOM = 1.25
#: The blurs the kernel runs (the median is numpy's).
NATIVE_BLURS = ("gaussian", "none")
#: OpenCV's Gaussian sigma for a 5 x 5 kernel, 0.3 ((5 - 1) / 2 - 1) + 0.8.
GAUSSIAN_SIGMA = 1.1
#: Which surface wins where two meet: the nearer (the paper), or a blend of both fills.
SURFACES = ("near", "near-far")
#: ``"near-far"``: the fills differ by more than this fraction of the nearer at a depth edge.
SURFACE_SPLIT = 0.1
#: ``"near-far"``: the square (pixels) in which a return the nearer fill covered makes the nearer win.
COVERED_WINDOW = 7
#: ``"near-far"``'s Gaussian (5 x 5): the blend's steps want a wider one than OpenCV's 1.1.
NEAR_FAR_SIGMA = 1.4



def _dilate_cross_3(image: np.ndarray) -> np.ndarray:
    """Dilation by the 3 x 3 cross (a pixel and its four neighbours), by shifted maxima."""
    out = image.copy()
    np.maximum(out[1:], image[:-1], out=out[1:])
    np.maximum(out[:-1], image[1:], out=out[:-1])
    np.maximum(out[:, 1:], image[:, :-1], out=out[:, 1:])
    np.maximum(out[:, :-1], image[:, 1:], out=out[:, :-1])
    return out


def _dilate_diamond_5(image: np.ndarray) -> np.ndarray:
    """Dilation by the 5 x 5 diamond (|dr| + |dc| <= 2): the 3 x 3 cross twice (their Minkowski
    sum), four times faster here than a 13-point footprint in scipy.ndimage, and identical (the
    border: an edge pixel's missing neighbours are no candidates, as with a replicated edge)."""
    return _dilate_cross_3(_dilate_cross_3(image))


def _nearest_filled(image: np.ndarray, axis: int) -> np.ndarray:
    """Each empty pixel (<= 0) the nearest filled pixel's value along ``axis`` (the earlier on a
    tie); pixels with none along it stay empty."""
    moved = np.moveaxis(image, axis, 0)
    length = moved.shape[0]
    filled = moved > 0
    positions = np.arange(length)[:, None]
    before = np.maximum.accumulate(np.where(filled, positions, -1), axis=0)
    after = np.minimum.accumulate(np.where(filled, positions, length)[::-1], axis=0)[::-1]
    gap_before = np.where(before >= 0, positions - before, length + 1)
    gap_after = np.where(after < length, after - positions, length + 1)
    source = np.where(gap_before <= gap_after, before, after)
    found = ~filled & (np.minimum(gap_before, gap_after) <= length)
    columns = np.arange(moved.shape[1])[None, :]
    result = np.where(found, moved[np.clip(source, 0, length - 1), columns], moved)
    return np.moveaxis(result, 0, axis)


def _fill_left_empty(image: np.ndarray) -> np.ndarray:
    """Pixels still empty after the fills: the nearest filled pixel of the column (the upper on a
    tie), else of the row (the left on a tie)."""
    if (image > 0).all():
        return image
    return _nearest_filled(_nearest_filled(image, 0), 1)


def _gaussian(image: np.ndarray, sigma: float = GAUSSIAN_SIGMA) -> np.ndarray:
    """A 5 x 5 Gaussian blur, mirrored border (OpenCV's at the default sigma)."""
    return ndimage.gaussian_filter(image, sigma, mode="mirror", truncate=2.0 / sigma)


def _fill_empty(image: np.ndarray, size: int) -> None:
    """Empty pixels (0) take a full size x size dilation of ``image`` (in place)."""
    empty = image <= 0
    if empty.any():
        image[empty] = ndimage.maximum_filter(image, size=size, mode="nearest")[empty]


def _extend_to_top(image: np.ndarray) -> np.ndarray:
    """Above each column's topmost filled pixel, the column takes its value (a column with none
    stays as it is)."""
    top = np.argmax(image > 0, axis=0)
    above = np.arange(image.shape[0])[:, None] < top[None, :]
    return np.where(above, image[top, np.arange(image.shape[1])][None, :], image)


def _fill_surface(shape: tuple[int, int], indices: np.ndarray, values: np.ndarray, *, extrapolate: bool,
                  median: bool, nearer: bool) -> np.ndarray:
    """Steps 1-6 (and the median and Gaussian of ``blur="median-gaussian"`` when ``median``) with
    the nearer surface winning where two meet (``nearer``, the paper's inversion), or the
    farther one (depth measured up from below the nearest return, so that a maximum keeps the
    farther); float32 depth (H, W), finite, not clipped."""
    low, high = float(values.min()), float(values.max())
    # D_max = 1.25 x the farthest return for depth >= 0 (the paper's ratio); any sample set (zeros,
    # a constant map) still inverts to values > 0, so that 0 keeps meaning "empty".
    margin = (INVERSION_HEADROOM - 1.0) * max(abs(high), high - low) or 1.0
    reference, sign = (high + margin, -1.0) if nearer else (low - margin, 1.0)
    # float32: the filters are memory-bound, and its 24 bits are 5 um at 80 m.
    image = np.zeros(shape, dtype=np.float32)
    image.ravel()[indices] = sign * (values - reference)
    image = _dilate_diamond_5(image)
    image = ndimage.grey_closing(image, size=(5, 5), mode="nearest")
    _fill_empty(image, 7)
    if extrapolate:
        image = _extend_to_top(image)
    _fill_empty(image, 31)
    if median:
        filled = image > 0
        image[filled] = ndimage.median_filter(image, size=5, mode="nearest")[filled]
        filled = image > 0
        image[filled] = _gaussian(image)[filled]
    image = _fill_left_empty(image)
    return reference + sign * image


def blend_surfaces(near: np.ndarray, far: np.ndarray, indices: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``surfaces="near-far"``'s blend of the nearer-wins and farther-wins fills (module notes):
    the nearer where the two differ by more than :data:`SURFACE_SPLIT` of it (a depth edge) and
    a return the nearer fill covered (one closer to the farther fill than to the nearer at its
    own pixel) lies within the :data:`COVERED_WINDOW`-wide square; their mean elsewhere."""
    near_flat, far_flat = near.ravel()[indices], far.ravel()[indices]
    covered = np.zeros(near.shape, dtype=np.float32)
    # (1e-4: a return the fills both keep is no covered one however float32 rounded them)
    covered.ravel()[indices] = 2.0 * values > (near_flat + far_flat) * (1.0 + 1e-4)
    covered_near = ndimage.maximum_filter(covered, COVERED_WINDOW, mode="nearest") > 0
    edge = (far - near) > SURFACE_SPLIT * np.abs(near)
    return np.where(edge & covered_near, near, 0.5 * (near + far))


def morphological_fill(shape: tuple[int, int], indices: np.ndarray, values: np.ndarray, *,
                       extrapolate: bool = True, blur: str = "median-gaussian",
                       surfaces: str = "near") -> np.ndarray:
    """Ku et al.'s pipeline on samples at flat ``indices`` with depth ``values`` (all > 0).

    Parameters
    ----------
    shape : tuple of int
        (H, W).
    indices : numpy.ndarray
        Flat indices of the samples.
    values : numpy.ndarray
        Their depth, > 0.
    extrapolate : bool
        Step 5, the extension to the top.
    blur : str
        One of :data:`BLURS` (module notes).
    surfaces : str
        One of :data:`SURFACES`: the nearer surface wins (the paper), or the blend of the
        nearer-wins and farther-wins fills (module notes).

    Returns
    -------
    numpy.ndarray
        float64 (H, W), finite, within [min(values), max(values)].
    """
    blur = check_choice(blur, name="blur", choices=BLURS)
    surfaces = check_choice(surfaces, name="surfaces", choices=SURFACES)
    low, high = float(values.min()), float(values.max())
    median = blur == "median-gaussian"
    depth = _fill_surface(shape, indices, values, extrapolate=extrapolate, median=median, nearer=True)
    sigma = GAUSSIAN_SIGMA
    if surfaces == "near-far":
        far = _fill_surface(shape, indices, values, extrapolate=extrapolate, median=median, nearer=False)
        depth, sigma = blend_surfaces(depth, far, indices, values), NEAR_FAR_SIGMA
    if blur == "gaussian":
        depth = _gaussian(depth, sigma)
    return np.clip(depth.astype(np.float64), low, high)


@dataclass(frozen=True)
class MorphologicalOptions(OptionsRecord):
    """The options of :func:`morphological` (``"morphological"``): its signature's defaults are
    these, the paper's setting."""

    extrapolate: bool = option(True, check="flag",
                               help="Extend each column's topmost value to the top of the image.")
    blur: str = option("median-gaussian", check="choice", choices=BLURS,
                       help="median-gaussian: the paper's 5x5 median and Gaussian blurs; gaussian: one Gaussian "
                            "of the result, no median; none: no blur.")
    surfaces: str = option("near", check="choice", choices=SURFACES,
                           help="near: the nearer surface wins where two meet (the paper); near-far: the fills "
                                "where the nearer and where the farther wins: the nearer at a depth edge with a "
                                "covered return within 7x7, their mean elsewhere.")
    engine: str | None = option(None, check="choice", choices=ENGINES, optional=True,
                                cli="--morphological-engine",  # --engine is the samplers'
                                help="Rust kernel (blur gaussian or none) or numpy (default: native where it runs).")


def morphological(acquisition: Acquisition, *, callback: Callback | None = None,
                  extrapolate: bool = MorphologicalOptions.extrapolate, blur: str = MorphologicalOptions.blur,
                  surfaces: str = MorphologicalOptions.surfaces,
                  engine: str | None = MorphologicalOptions.engine) -> tuple[np.ndarray, ReconstructionInfo]:
    """Ku et al.'s classical depth completion (CRV 2018) of the acquisition's returned samples.

    Parameters
    ----------
    acquisition : Acquisition
        The samples; no-returns (NaN) are left out.
    callback : callable, optional
        ``callback(1, depth, record)`` once, with the result.
    extrapolate : bool
        Extend each column's topmost value to the top of the image (the paper's setting).
    blur : str
        ``"median-gaussian"``: the paper's blurs; ``"gaussian"``: one Gaussian of the result,
        no median; ``"none"``.
    surfaces : str
        ``"near"``: the nearer surface wins where two meet (the paper); ``"near-far"``: the
        blend of the nearer-wins and farther-wins fills (module notes).
    engine : {"native", "numpy"} or None
        The Rust kernel or numpy (the same pipeline to float32 rounding); the kernel runs
        ``blur="gaussian"`` and ``"none"``. None: native when built and the blur is one of those.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W), finite, within the range of the samples.
    info : ReconstructionInfo
        One iteration, no objective, the wall time.

    Raises
    ------
    ValueError
        ``blur`` not one of :data:`BLURS`, ``surfaces`` not one of :data:`SURFACES`, ``engine="native"`` with the median, or no returned
        sample.
    RuntimeError
        ``engine="native"`` without a kernel that has this core.
    """
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    blur = check_choice(blur, name="blur", choices=BLURS)
    surfaces = check_choice(surfaces, name="surfaces", choices=SURFACES)
    if engine is None:
        engine = "native" if _native_fill is not None and blur in NATIVE_BLURS else "numpy"
    engine = resolve_engine(engine)
    if engine == "native" and _native_fill is None:
        raise RuntimeError("engine='native' was asked for but this build of sparsescan._native has no "
                           "morphological_fill; rebuild it (pip install -e .) or pass engine='numpy'")
    if engine == "native" and blur not in NATIVE_BLURS:
        raise ValueError(f"engine='native' runs blur={' or '.join(map(repr, NATIVE_BLURS))}; "
                         f"blur={blur!r} (its median) runs in numpy: pass engine='numpy' or None")
    start = time.perf_counter()
    indices, values = returned_samples(acquisition)
    if engine == "native" and _native_fill is not None:  # (None was refused above)
        depth = _native_fill(indices, values, acquisition.shape, extrapolate=bool(extrapolate), blur=blur == "gaussian",
                             near_far=surfaces == "near-far")
    else:
        depth = morphological_fill(acquisition.shape, indices, values, extrapolate=bool(extrapolate), blur=blur,
                                   surfaces=surfaces)
    wall = time.perf_counter() - start
    if callback is not None:
        callback(1, depth, {"iteration": 1, "objective": None, "wall_s": wall})
    return depth, ReconstructionInfo(method="morphological", iterations=1, objective=None, wall_s=wall, converged=True,
                                     options={"extrapolate": bool(extrapolate), "blur": blur, "surfaces": surfaces,
                                              "engine": engine, "samples_used": int(indices.size)})


MORPHOLOGICAL = Reconstructor("morphological", morphological, MorphologicalOptions,
                              "Ku et al. (CRV 2018): inverted depth, diamond dilation, hole closing and fills, "
                              "extension to the top, median + Gaussian blur.")


__all__ = ["BLURS", "MORPHOLOGICAL", "MorphologicalOptions", "NATIVE_BLURS", "SURFACES", "blend_surfaces", "morphological",
           "morphological_fill"]
