"""The simulated LiDAR: the only way a sampler learns depth.

A sampler asks ``measure(indices)`` exactly as a LiDAR controller asks its scanner. Each call is
one *stage* of the acquisition; the sensor records which pixels were asked for, in which order,
and how much compute time the sampler spent since the previous call (``t_pos`` of eq. 9: the time
to decide where to measure). Pixels without ground truth come back as NaN, like a LiDAR that gets
no echo.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._validate import check_flat_indices
from .engine import native_function
from .scene import Scene

#: The Rust check-and-set; None without the kernel (the numpy checks below do the same, slower).
_native_measure: Callable[..., bool] | None = native_function("sensor_measure")


@dataclass(frozen=True, slots=True)
class Stage:
    """One call of ``SimulatedLidar.measure``.

    ``indices`` are flat indices ``i = row * W + col`` (eq. 26), in the order they were measured;
    ``t_pos_s`` is the sampler's compute time since the previous stage (or since the sensor was
    created, for the first one).
    """

    name: str
    indices: np.ndarray
    t_pos_s: float

    @property
    def count(self) -> int:
        return int(self.indices.size)


class SimulatedLidar:
    """Measures a Scene at flat indices, refusing out-of-range and repeated positions.

    The sensor keeps the record of what it measured: every index and value in measurement order,
    in one buffer that grows by doubling (``measured_indices``, ``measured_values``); each stage
    is a read-only view of its part, so building the Acquisition copies nothing.

    Every check costs O(samples) of the call, never O(pixels) or a sort: the measured pixels are
    a boolean mask. With the Rust kernel built, one pass over the indices checks the range, checks
    and sets the mask (a repeat inside the call and one across stages are both a set entry) and
    writes the record (``sparsescan._native.sensor_measure``). Without it, numpy: a repeat inside
    one call is found by writing each index's position in the call to a scratch map and reading
    it back (two indices that collide cannot both read back their own position), and marking the
    mask is deferred to the next call that needs it, so a single-stage sampler (the grid) never
    pays for it. When the kernel refuses a call, the numpy checks run to say why, so the errors
    are the same either way. A native kernel that computes positions itself can have them
    measured in its own pass (:meth:`measure_computed`: the k-NN refinement's S2), with the same
    checks and no array of positions in between.
    """

    def __init__(self, scene: Scene, *, clock=time.perf_counter) -> None:
        if not isinstance(scene, Scene):
            raise TypeError(f"scene must be a sparsescan.Scene; got {type(scene).__name__}")
        self._scene = scene
        self._shape = scene.shape
        self._flat = scene.depth.ravel()
        self._kernel = _native_measure if self._flat.dtype == _FLOAT64 else None
        # Allocated when first needed: a one-stage sampler on the numpy path never needs it.
        self._measured: np.ndarray | None = None
        self._marked = 0  # record entries already set in the mask
        self._record_indices, self._shown_indices = _EMPTY_INDICES, _EMPTY_INDICES_SHOWN
        self._record_values, self._shown_values = _EMPTY_VALUES, _EMPTY_VALUES_SHOWN
        self._count = 0
        self._stages: list[Stage] = []
        self._clock = clock
        self._last = clock()

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def size(self) -> int:
        return self._flat.size

    @property
    def stages(self) -> tuple[Stage, ...]:
        return tuple(self._stages)

    @property
    def measured_indices(self) -> np.ndarray:
        """Every flat index measured so far, stage after stage in measurement order (read-only)."""
        return self._shown_indices[:self._count]

    @property
    def measured_values(self) -> np.ndarray:
        """The depth measured at each of ``measured_indices``, NaN for no echo (read-only)."""
        return self._shown_values[:self._count]

    @property
    def measured_mask(self) -> np.ndarray:
        """Which pixels have been measured so far: a read-only view, up to date when read."""
        return _read_only(self._mark())

    @property
    def color(self) -> np.ndarray | None:
        """The colour view: a camera beside the LiDAR sees it without measuring depth."""
        return self._scene.color

    @property
    def pose(self) -> np.ndarray | None:
        """The sensor's pose (4 x 4 sensor-to-world, read-only) or None: what an IMU or odometry
        beside the LiDAR tells it before it measures anything (a temporal sampler's ego-motion)."""
        return self._scene.pose

    @property
    def timestamp(self) -> float | None:
        """The frame's time in seconds, or None: the sensor's own clock, known before measuring."""
        return self._scene.timestamp

    def reset_clock(self) -> None:
        """Start counting t_pos from now (a sampler calls this when it starts work)."""
        self._last = self._clock()

    def reserve(self, samples: int) -> None:
        """Room in the record for ``samples`` measurements in all (at most the scene's size).

        A sampler that knows its frame's sample count (or a bound on it) says so before its first
        stage, and the record is allocated once; without it, the record grows by doubling.
        """
        # A bool is neither: type(True) is bool, and numpy's bool is no np.integer.
        integer = type(samples) is int or isinstance(samples, np.integer)
        if not integer or samples < 0:
            raise ValueError(f"samples must be an integer >= 0; got {samples!r}")
        self._reserve(min(int(samples), self._flat.size))

    def measure(self, indices, *, stage: str = "stage") -> np.ndarray:
        """Depth at the flat ``indices`` (read-only); NaN where the scene has no echo (unknown truth)."""
        t_pos = self._clock() - self._last
        start = self._count
        kernel = self._kernel
        if not (kernel is not None and self._measure_native(kernel, indices, start)):
            self._measure_numpy(indices)
        end = self._count
        # Slices of the read-only views of the record, so read-only themselves.
        self._stages.append(Stage(stage, self._shown_indices[start:end], float(t_pos)))
        values = self._shown_values[start:end]
        self._last = self._clock()
        return values

    def measure_computed(self, kernel: Callable[..., tuple[int, object]], *,
                         stage: str = "stage") -> tuple[np.ndarray, object] | None:
        """Measure the positions a native kernel computes, checked and recorded by the kernel in
        the pass that makes them, with no array of positions in between.

        Parameters
        ----------
        kernel : callable
            A ``sparsescan._native`` function with its other arguments bound (the k-NN sampler's
            ``refine_knn(..., into=...)``), called as ``kernel(depth, measured, record_indices,
            record_values)`` with the free part of the record (views apart from what earlier
            stages hold, which the kernel's input may view): it writes each position and the depth
            there into them with :meth:`measure`'s checks (in range, not measured before, no
            repeat) and returns ``(n, result)``, ``n`` the positions measured, or ``-needed - 1``
            when it measured none: the record lacks room for ``needed`` (it is grown and the
            kernel called again) or a check failed.
        stage : str
            The stage's name.

        Returns
        -------
        (numpy.ndarray, object) or None
            The values measured (read-only) and the kernel's ``result``; None without the Rust
            kernel or when a check failed, nothing recorded: the caller then computes the
            positions and :meth:`measure` says what is wrong with them. ``t_pos`` of the stage
            ends when the kernel returns, so it holds the kernel's computation.
        """
        if self._kernel is None:
            return None
        start = self._count
        while True:
            n, result = kernel(self._flat, self._mark(), self._record_indices[start:], self._record_values[start:])
            if n >= 0:
                break
            needed = -n - 1
            if needed > self._flat.size - start or start + needed <= self._record_indices.size:
                return None  # a check failed, or more positions than pixels: measure() says which
            self._reserve(start + needed)
        now = self._clock()
        end = start + n
        self._count = self._marked = end
        self._stages.append(Stage(stage, self._shown_indices[start:end], float(now - self._last)))
        self._last = self._clock()
        return self._shown_values[start:end], result

    def _measure_native(self, kernel: Callable[..., bool], indices, start: int) -> bool:
        """The kernel's one pass; False where the numpy path must run (it raises the error)."""
        idx = np.asarray(indices)
        if idx.ndim != 1 or idx.size > self._flat.size - start:
            return False
        if idx.dtype != _INT64:
            if idx.size and idx.dtype.kind not in "iu":
                return False
            idx = idx.astype(np.int64)
        end = start + idx.size
        self._reserve(end)
        if not kernel(idx, self._flat, self._mark(), self._record_indices, self._record_values, start):
            return False
        self._count = self._marked = end
        return True

    def _measure_numpy(self, indices) -> None:
        idx = check_flat_indices(indices, size=self.size)
        if not _strictly_increasing(idx):
            self._refuse_repeats(idx)
        if self._count:
            already = self._mark().take(idx, mode="wrap")
            if already.any():
                raise ValueError(f"index {idx[already][0]} was already measured in an earlier stage")
        # Distinct and unmeasured, so the record has room: at most size entries in all.
        start, end = self._count, self._count + idx.size
        self._reserve(end)
        self._record_indices[start:end] = idx
        # The indices are checked to be in range, so "wrap" never wraps; it skips numpy's own check.
        self._flat.take(idx, out=self._record_values[start:end], mode="wrap")
        self._count = end

    def _reserve(self, end: int) -> None:
        """Room in the record for ``end`` entries (``end`` <= size, checked by the caller)."""
        capacity = self._record_indices.size
        if end <= capacity:
            return
        capacity = min(self._flat.size, max(end, 2 * capacity))
        indices = np.empty(capacity, dtype=np.int64)
        values = np.empty(capacity, dtype=np.float64)
        count = self._count
        if count:
            # Skipped for an empty record (a new sensor): the two empty copies took 1.4 of 3.1 us.
            indices[:count] = self._record_indices[:count]
            values[:count] = self._record_values[:count]
        self._record_indices, self._record_values = indices, values
        # The record stays writeable for the sensor; everything handed out is a slice of these.
        self._shown_indices, self._shown_values = _read_only(indices), _read_only(values)
        if count:
            # Values handed out before keep the old buffer, which never changes again; the
            # stages move to the new one, so that the frame holds one buffer.
            start = 0
            stages = []
            for stage in self._stages:
                stop = start + stage.count
                stages.append(Stage(stage.name, self._shown_indices[start:stop], stage.t_pos_s))
                start = stop
            self._stages = stages

    def ground_truth_for_oracle(self) -> np.ndarray:
        """The whole ground truth (H, W), NaN where it is unknown: read-only, and the oracle
        sampler's privilege alone [12] (it reads the truth's gradient, which no real LiDAR has
        before measuring). Every other sampler learns depth only through :meth:`measure`."""
        # A view of the read-only depth: it cannot be made writeable again.
        return _read_only(self._scene.depth)

    def _refuse_repeats(self, idx: np.ndarray) -> None:
        if idx.size > self.size:
            raise ValueError("indices must not repeat within one measurement call")
        positions = _position_scratch(self.size)
        order = np.arange(idx.size, dtype=positions.dtype)
        positions[idx] = order
        if not (positions.take(idx, mode="wrap") == order).all():
            raise ValueError("indices must not repeat within one measurement call")

    def _mark(self) -> np.ndarray:
        """The mask of measured pixels, with every stage marked."""
        if self._measured is None:
            self._measured = np.zeros(self.size, dtype=bool)
        if self._marked < self._count:
            self._measured[self._record_indices[self._marked:self._count]] = True
            self._marked = self._count
        return self._measured


_INT64 = np.dtype(np.int64)
_FLOAT64 = np.dtype(np.float64)


def _read_only(array: np.ndarray) -> np.ndarray:
    """A read-only view of ``array``: slices of it are read-only too."""
    view = array.view()
    view.setflags(write=False)
    return view


# A new sensor's record: empty, so shared (nothing can be written to a zero-length buffer).
_EMPTY_INDICES = np.empty(0, dtype=np.int64)
_EMPTY_VALUES = np.empty(0, dtype=np.float64)
_EMPTY_INDICES_SHOWN, _EMPTY_VALUES_SHOWN = _read_only(_EMPTY_INDICES), _read_only(_EMPTY_VALUES)

_SCRATCH = threading.local()


def _position_scratch(size: int) -> np.ndarray:
    """A map of at least ``size`` entries for the repeat check, one per thread, kept between
    sensors: its contents never matter (a call reads back only the entries it wrote), and a
    fresh map each time would cost its page faults on every frame."""
    positions = getattr(_SCRATCH, "positions", None)
    if positions is None or positions.size < size or (size > 2**31 and positions.dtype != np.int64):
        positions = np.empty(size, dtype=np.int32 if size <= 2**31 else np.int64)
        _SCRATCH.positions = positions
    return positions


def _strictly_increasing(idx: np.ndarray) -> bool:
    """Whether ``idx`` increases strictly (a raster scan), so that no index can repeat."""
    # Most orders that are not increasing show it in their first few entries.
    head = idx[:64]
    if not (head[1:] > head[:-1]).all():
        return False
    return bool((idx[1:] > idx[:-1]).all())
