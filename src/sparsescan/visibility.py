"""Which returns of a projected scan the camera cannot see: the visibility step of a camera plane.

A LiDAR mounted above and beside the camera sees past a foreground edge where the camera does
not (parallax), and a sweep taken from elsewhere (a neighbouring frame) sees behind what is in
front of the camera now. Projected into the image, such a return lands *among* the returns of
the nearer surface that hides it. The test: a return at depth d is hidden when, within
``reach`` pixels, there are nearer returns (by more than ``max(tolerance_m, tolerance x d)``)
on **both** sides of it -- left and right, or above and below. A return just beside a
foreground edge has nearer returns on one side only and is kept; a sandwiched one is dropped.
Two sides rather than the whole neighbourhood is what keeps the background at every depth edge
(a plain window test removes it within ``reach`` pixels of each edge).

Two engines, the same mask bit for bit: numpy on the whole image (four one-sided minimum filters,
``scipy.ndimage``, O(pixels): the reference), and the Rust kernel
(``native/kernel/src/visibility.rs``), which walks the returns only and stops at the first nearer
return on each side ("the minimum is below the limit" is "some return is below it"), skipping
16 pixels at a time where none is above zero. On the shared drive's frames 5-14 (1216 x 352,
about 4 % returns) the kernel takes 0.68-0.74 ms a frame against numpy's 8.6-8.9 ms (12.2-12.8x),
the same mask on every frame (``python benchmarks/bench_completion.py --visibility --repeats 3``,
load 0.9).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ._validate import check_positive_real
from .engine import native_function, resolve_engine

#: Pixels each side searched for a nearer surface.
DEFAULT_REACH = 4
#: Relative depth margin behind which a return counts as hidden.
DEFAULT_TOLERANCE = 0.05
#: Its floor in the depth's unit (metres on a camera plane).
DEFAULT_TOLERANCE_M = 0.5
#: The largest reach accepted.
MAX_REACH = 64

_native_hidden: Callable[..., NDArray[np.bool_]] | None = native_function("hidden_returns")


def _one_sided_minimum(depth: NDArray[np.float64], reach: int, axis: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per pixel, the minimum over the ``reach`` pixels before it and over those after it along ``axis``."""
    pad = [(0, 0)] * depth.ndim
    pad[axis] = (reach + 1, reach + 1)
    padded = np.pad(depth, pad, constant_values=np.inf)
    window = ndimage.minimum_filter1d(padded, size=reach, axis=axis, mode="constant", cval=np.inf)
    # window[k] covers [k - reach // 2, k + (reach - 1) // 2] (scipy's centring): shifted by
    # 1 + (reach - 1) // 2 it ends at c - 1 (before), by 1 + reach // 2 it starts at c + 1 (after).
    length = depth.shape[axis]
    offset = reach + 1
    head, tail = 1 + (reach - 1) // 2, 1 + reach // 2
    before = np.take(window, np.arange(offset - head, offset - head + length), axis=axis)
    after = np.take(window, np.arange(offset + tail, offset + tail + length), axis=axis)
    return before, after


def hidden_returns(depth: ArrayLike, *, reach: int = DEFAULT_REACH, tolerance: float = DEFAULT_TOLERANCE,
                   tolerance_m: float = DEFAULT_TOLERANCE_M, engine: str | None = None) -> NDArray[np.bool_]:
    """The returns of a sparse depth map hidden behind a nearer surface (module notes).

    Parameters
    ----------
    depth : array_like
        (H, W) sparse depth, > 0 at returns, NaN (or <= 0) elsewhere.
    reach : int
        Pixels searched on each side, in [1, MAX_REACH].
    tolerance : float
        Relative margin, in [0, 1).
    tolerance_m : float
        The margin's floor in the depth's unit, > 0.
    engine : {"native", "numpy"} or None
        The Rust kernel or the numpy reference (the same mask); None: native when built.

    Returns
    -------
    numpy.ndarray
        bool (H, W): True at the hidden returns.

    Raises
    ------
    ValueError
        When ``depth`` is not 2-D or an option is out of range.
    RuntimeError
        ``engine="native"`` without a built kernel.
    """
    values = np.asarray(depth, dtype=np.float64)
    if values.ndim != 2 or values.size == 0:
        raise ValueError(f"depth must be a non-empty 2-D array (H, W); got shape {values.shape}")
    if isinstance(reach, bool) or not isinstance(reach, (int, np.integer)) or not 1 <= reach <= MAX_REACH:
        raise ValueError(f"reach must be an integer in [1, {MAX_REACH}]; got {reach!r}")
    if not isinstance(tolerance, (int, float)) or not 0 <= tolerance < 1:
        raise ValueError(f"tolerance must be a number in [0, 1); got {tolerance!r}")
    tolerance_m = check_positive_real(tolerance_m, name="tolerance_m")
    if resolve_engine(engine) == "native" and _native_hidden is not None:
        return _native_hidden(values, reach=int(reach), tolerance=float(tolerance), tolerance_m=tolerance_m)
    with np.errstate(invalid="ignore"):
        known = np.isfinite(values) & (values > 0)
    surface = np.where(known, values, np.inf)
    limit = np.where(known, values - np.maximum(tolerance_m, tolerance * np.where(known, values, 0.0)), -np.inf)
    hidden = np.zeros(values.shape, dtype=bool)
    for axis in (1, 0):
        before, after = _one_sided_minimum(surface, int(reach), axis)
        hidden |= (before < limit) & (after < limit)
    return hidden & known


__all__ = ["DEFAULT_REACH", "DEFAULT_TOLERANCE", "DEFAULT_TOLERANCE_M", "MAX_REACH", "hidden_returns"]
