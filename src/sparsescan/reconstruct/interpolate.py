"""Interpolation baselines: nearest, linear and cubic (Clough-Tocher) from the returned samples.

The Delaunay triangulation of a pattern is built once and reused by ``linear`` and ``cubic``
(and by the warm start of L1-TV2): triangulating ~10^4 points costs more than evaluating the
interpolant on a full frame, and the same pattern is reconstructed several times in a sweep.
Pixels outside the convex hull of the samples take the value of their nearest sample, so every
method returns a finite map on the whole field of view. The nearest sample of every pixel comes
from an exact Euclidean distance transform of the sampling mask (scipy.ndimage), ten times
faster than querying a k-d tree for each pixel; ties between equidistant samples go to the one
the transform meets first.

No-return samples (NaN) carry no depth and are left out before anything is built.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.interpolate import CloughTocher2DInterpolator, LinearNDInterpolator
from scipy.spatial import Delaunay, QhullError

from ..acquisition import Acquisition
from .reconstructor import NoOptions, Reconstructor
from .result import Callback, ReconstructionInfo

INTERPOLATION_METHODS = ("nearest", "linear", "cubic")

#: How many triangulations to keep; one sweep step rarely touches more than a few patterns.
_CACHE_SIZE = 8


class SamplePattern:
    """The returned samples of one acquisition, with the structures built on their positions.

    ``indices`` are the flat indices of the samples with an echo (sorted), ``values`` their depth.
    ``nearest`` (every pixel's nearest sample, by an exact Euclidean distance transform) and
    ``triangulation`` (Delaunay, or None when the points do not span a plane: fewer than three,
    or all on a line) are built on first use and shared by every acquisition with the same
    pattern, whatever its values.
    """

    def __init__(self, shape: tuple[int, int], indices: np.ndarray, values: np.ndarray,
                 cached: dict[str, Any]) -> None:
        self.shape = shape
        self.indices = indices
        self.values = values
        self._cached = cached

    @property
    def points(self) -> np.ndarray:
        """(row, col) of each sample, float64."""
        return np.column_stack(np.divmod(self.indices, self.shape[1])).astype(np.float64)

    @property
    def nearest(self) -> np.ndarray:
        """For each pixel (flat), the position in ``indices`` of its nearest sample."""
        if "nearest" not in self._cached:
            unsampled = np.ones(self.shape[0] * self.shape[1], dtype=bool)
            unsampled[self.indices] = False
            rows, cols = ndimage.distance_transform_edt(unsampled.reshape(self.shape), return_distances=False,
                                                        return_indices=True)
            nearest_flat = (rows * self.shape[1] + cols).ravel()
            self._cached["nearest"] = np.searchsorted(self.indices, nearest_flat)
        return self._cached["nearest"]

    @property
    def triangulation(self) -> Delaunay | None:
        if "triangulation" not in self._cached:
            self._cached["triangulation"] = _triangulate(self.points)
        return self._cached["triangulation"]


_pattern_cache: OrderedDict[tuple[Any, ...], tuple[np.ndarray, dict[str, Any]]] = OrderedDict()
# Threaded executors may reconstruct concurrently; the LRU bookkeeping must not interleave.
_cache_lock = threading.Lock()


def clear_pattern_cache() -> None:
    """Forget every cached pattern structure (benchmarks use it to time cold calls)."""
    with _cache_lock:
        _pattern_cache.clear()


def returned_samples(acquisition: Acquisition) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices and values of the samples that came back with an echo, checked in
    O(samples) with a pixel bitmap: no sorting, no hashing (``np.unique`` was a visible share of
    the real-time ``morphological``'s frame)."""
    if not isinstance(acquisition, Acquisition):
        raise TypeError(f"acquisition must be a sparsescan Acquisition; got {type(acquisition).__name__}")
    keep = np.isfinite(acquisition.values)
    indices, values = acquisition.indices[keep], acquisition.values[keep]
    if indices.size == 0:
        raise ValueError("acquisition has no returned sample (every value is NaN or there are none): "
                         "nothing to reconstruct from")
    if indices.min() < 0 or indices.max() >= acquisition.size:
        raise ValueError(f"acquisition indices must lie in [0, {acquisition.size}); got range "
                         f"[{indices.min()}, {indices.max()}]")
    seen = np.zeros(acquisition.size, dtype=bool)
    seen[indices] = True
    if np.count_nonzero(seen) != indices.size:
        raise ValueError("acquisition indices must not repeat a pixel")
    return indices, values


def sample_pattern(acquisition: Acquisition) -> SamplePattern:
    """The acquisition's returned samples with their pattern's structures (cached per pattern)."""
    indices, values = returned_samples(acquisition)
    order = np.argsort(indices, kind="stable")
    indices, values = indices[order], values[order]
    key = (*acquisition.shape, indices.size, hash(indices.tobytes()))
    with _cache_lock:
        entry = _pattern_cache.get(key)
        if entry is not None and np.array_equal(entry[0], indices):
            _pattern_cache.move_to_end(key)
        else:
            entry = (indices.copy(), {})
            _pattern_cache[key] = entry
            while len(_pattern_cache) > _CACHE_SIZE:
                _pattern_cache.popitem(last=False)
    return SamplePattern(acquisition.shape, indices, values, entry[1])


def _triangulate(points: np.ndarray) -> Delaunay | None:
    if points.shape[0] < 3:
        return None
    try:
        return Delaunay(points)
    except QhullError:  # collinear or otherwise degenerate: no plane to interpolate on
        return None


def interpolate_pattern(pattern: SamplePattern, method: str) -> np.ndarray:
    """The dense (H, W) map of ``method`` on a prepared pattern (no validation, no timing)."""
    if method not in INTERPOLATION_METHODS:
        raise ValueError(f"method must be one of {INTERPOLATION_METHODS}; got {method!r}")
    triangulation = None if method == "nearest" else pattern.triangulation
    if triangulation is None:
        dense = pattern.values[pattern.nearest]
    else:
        rows, cols = np.indices(pattern.shape)
        query = np.column_stack([rows.ravel(), cols.ravel()]).astype(np.float64)
        interpolator = LinearNDInterpolator if method == "linear" else CloughTocher2DInterpolator
        dense = interpolator(triangulation, pattern.values, fill_value=np.nan)(query)
        outside = ~np.isfinite(dense)
        if outside.any():
            dense[outside] = pattern.values[pattern.nearest[outside]]
    dense = dense.reshape(pattern.shape)
    # The samples are exact measurements; put them back bit for bit.
    dense.ravel()[pattern.indices] = pattern.values
    return dense


def _interpolate(acquisition: Acquisition, method: str,
                 callback: Callback | None) -> tuple[np.ndarray, ReconstructionInfo]:
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    start = time.perf_counter()
    pattern = sample_pattern(acquisition)
    dense = interpolate_pattern(pattern, method)
    wall = time.perf_counter() - start
    if callback is not None:
        callback(1, dense, {"iteration": 1, "objective": None, "wall_s": wall})
    info = ReconstructionInfo(
        method=method, iterations=1, objective=None, wall_s=wall, converged=True,
        options={"fallback_nearest": method != "nearest" and pattern.triangulation is None,
                 "samples_used": int(pattern.indices.size)},
    )
    return dense, info


def interpolate_nearest(acquisition: Acquisition, *,
                       callback: Callback | None = None) -> tuple[np.ndarray, ReconstructionInfo]:
    """Each pixel takes the depth of its nearest returned sample (Euclidean, in pixels).

    Parameters
    ----------
    acquisition : Acquisition
        The samples; no-returns (NaN) are left out.
    callback : callable, optional
        ``callback(1, depth, record)`` once, with the result.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W); the samples are kept exactly.
    info : ReconstructionInfo
        One iteration, no objective, the wall time.

    Raises
    ------
    TypeError
        A callback that is not callable.
    """
    return _interpolate(acquisition, "nearest", callback)


def interpolate_linear(acquisition: Acquisition, *,
                       callback: Callback | None = None) -> tuple[np.ndarray, ReconstructionInfo]:
    """Piecewise-linear on the Delaunay triangulation of the samples; nearest outside the hull.

    Parameters
    ----------
    acquisition : Acquisition
        The samples; no-returns (NaN) are left out.
    callback : callable, optional
        ``callback(1, depth, record)`` once, with the result.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W); the samples are kept exactly.
    info : ReconstructionInfo
        One iteration, no objective, the wall time.

    Raises
    ------
    TypeError
        A callback that is not callable.
    """
    return _interpolate(acquisition, "linear", callback)


def interpolate_cubic(acquisition: Acquisition, *,
                       callback: Callback | None = None) -> tuple[np.ndarray, ReconstructionInfo]:
    """C1 piecewise-cubic Clough-Tocher on the same triangulation; nearest outside the hull.

    Parameters
    ----------
    acquisition : Acquisition
        The samples; no-returns (NaN) are left out.
    callback : callable, optional
        ``callback(1, depth, record)`` once, with the result.

    Returns
    -------
    depth : numpy.ndarray
        float64 (H, W); the samples are kept exactly.
    info : ReconstructionInfo
        One iteration, no objective, the wall time.

    Raises
    ------
    TypeError
        A callback that is not callable.
    """
    return _interpolate(acquisition, "cubic", callback)


NEAREST = Reconstructor("nearest", interpolate_nearest, NoOptions, "Nearest returned sample (Voronoi cells).")
LINEAR = Reconstructor("linear", interpolate_linear, NoOptions,
                       "Piecewise-linear on the Delaunay triangulation of the samples.")
CUBIC = Reconstructor("cubic", interpolate_cubic, NoOptions,
                      "Clough-Tocher cubic on the Delaunay triangulation of the samples.")
