"""The previous frame brought forward: its reconstruction moved into the current frame's layout.

A temporal sampler (and a receiver that rebuilds its plan) predicts the current range image from
what it already holds: the previous frame's reconstruction, which cells of it gave no return,
and the sensor's motion between the two sweeps. :func:`bring_forward` does it in four steps:

1. each cell of the previous frame becomes a point of its layout (the cell's azimuth and its
   row's elevation, at the reconstructed range); a cell taken for a no-return becomes a
   direction only (a return farther than the sensor sees);
2. the points move by the relative pose ``inv(pose_now) @ pose_before`` (a direction only turns);
3. each lands in the current layout's cell of its azimuth and of the row whose elevation is
   nearest, and a z-buffer keeps the nearest return of each cell (a no-return direction loses to
   any point: the sensor would see that point first);
4. cells that nothing landed on (disocclusions, and the gaps a near surface opens as it comes
   closer) take the farther of the two nearest cells of their row that something landed on
   (what lay behind; of the nearest row that has one, where a whole row is empty).

Assumptions, and what breaks them:

- **The world is static.** A moving car or pedestrian is predicted where it stood a sweep ago
  (about 1 m off at 10 m/s and 10 Hz); the planner's floor grid bounds what this costs.
- **No rolling-shutter correction.** A sweep takes 0.1 s and the vehicle moves about 1 m in it;
  the scan is treated as taken at one instant (the frame's timestamp), so the start and the end of
  a sweep are off by up to that motion in opposite directions.
- **One layout for the sequence, one elevation per row** (:func:`sparsescan.data.range_image.fixed_layout`):
  a beam's apparent elevation drifts with range, so near surfaces land a row off now and then.
- **The pose is right.** A wrong pose moves the whole prediction; a lost pose or a scene cut must
  not be brought forward at all (the temporal samplers fall back to the k-NN sampler).

All of it is vectorised numpy, O(cells) but for the z-buffer's ``minimum.at``:
``benchmarks/bench_sequences.py`` measures it on the shared drive (65 x 502) and on a 128 x 1024
Ouster-sized layout.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ..data.range_image import RangeImageGeometry
from ..scene import check_pose

if TYPE_CHECKING:
    from .previous import PreviousFrame


#: Where a no-return is put while it is brought forward: beyond any sensor's range.
FAR_M = 1.0e9


@dataclass(frozen=True, eq=False)
class Prediction:
    """A frame predicted from the one before.

    Attributes
    ----------
    range_m:
        The predicted range (H, W) in metres; NaN where a no-return is predicted.
    landed:
        Cells something of the previous frame landed on (the others were filled from a neighbour).
    """

    range_m: NDArray[np.float64]
    landed: NDArray[np.bool_]

    @property
    def returns(self) -> NDArray[np.bool_]:
        """Cells predicted to give a return."""
        return np.isfinite(self.range_m)


@dataclass(frozen=True, eq=False)
class _LayoutTables:
    directions: NDArray[np.float64]  # (H*W, 3) unit vectors of the cells
    row_order: NDArray[np.intp]  # rows sorted by elevation, highest first
    negative_sine_bounds: NDArray[np.float64]  # -sin of the elevations between sorted rows (ascending)


_TABLES: weakref.WeakKeyDictionary[RangeImageGeometry, _LayoutTables] = weakref.WeakKeyDictionary()


def _tables(layout: RangeImageGeometry) -> _LayoutTables:
    """The layout's cell directions and elevation table, computed once per layout."""
    tables = _TABLES.get(layout)
    if tables is None:
        phi = np.radians(layout.column_azimuth_deg())[None, :]
        theta = np.asarray(layout.elevation_rad, dtype=np.float64)
        directions = np.stack([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi),
                               np.broadcast_to(np.sin(theta), theta.shape)], axis=-1).reshape(-1, 3)
        row_elevation = np.median(theta, axis=1)
        order = np.argsort(-row_elevation, kind="stable")
        sorted_elevation = row_elevation[order]
        bounds = 0.5 * (sorted_elevation[1:] + sorted_elevation[:-1])
        tables = _LayoutTables(directions=directions, row_order=order, negative_sine_bounds=-np.sin(bounds))
        _TABLES[layout] = tables
    return tables


def relative_pose(pose_before: ArrayLike, pose_now: ArrayLike) -> NDArray[np.float64]:
    """The transform from the earlier sensor frame into the current one, ``inv(pose_now) @ pose_before``.

    Parameters
    ----------
    pose_before, pose_now
        4 x 4 sensor-to-world poses of the two frames (checked rigid).

    Returns
    -------
    numpy.ndarray
        4 x 4 float64.
    """
    before = check_pose(pose_before, name="pose_before")
    now = check_pose(pose_now, name="pose_now")
    inverse = np.eye(4)
    inverse[:3, :3] = now[:3, :3].T
    inverse[:3, 3] = -now[:3, :3].T @ now[:3, 3]
    return inverse @ before


def no_returns_from_samples(shape: tuple[int, int], indices: ArrayLike, values: ArrayLike) -> NDArray[np.bool_]:
    """The cells of a frame taken for no-returns: those whose nearest sample got no echo (NaN),
    less the border of each such region (a cell stays a no-return only where its 3 x 3
    neighbourhood is one too).

    This is all a receiver knows of where a frame returned nothing: its samples (a reconstruction
    fills every cell). Nearest in the plane (a Euclidean distance transform): on the shared drive
    it predicts the next frame's no-returns better than the nearest sample along the row (the
    planner with floor share 0.5 and one round: 0.81x k-NN's RMSE at xi = 0.1 with it, 0.88x with
    the row's). Where a no-return region ends is known only to within the sample spacing, and a
    far surface's returns come and go there, so its border cells keep the reconstruction's depth
    and stay plannable: with the temporal planner's defaults of the time (hardness "error") this
    took its mean RMSE from 0.606x to 0.513x k-NN's at xi = 0.2 on the drive (0.723x to 0.727x at
    0.1), and on the Ouster recording, not used to choose it, from 0.764x to 0.687x (0.837x to
    0.754x at 0.1); measured against k-NN's kernel spec v1, whose gradient took a no-return for 0.

    Parameters
    ----------
    shape
        The frame's (H, W).
    indices, values
        Its samples: flat indices and measured values (NaN for no echo).

    Returns
    -------
    numpy.ndarray
        bool (H, W).
    """
    height, width = shape
    indices = np.asarray(indices, dtype=np.int64)
    values = np.asarray(values, dtype=np.float64)
    if indices.shape != values.shape or indices.ndim != 1:
        raise ValueError(f"indices and values must be 1-D of one length; got {indices.shape} and {values.shape}")
    if indices.size and (indices.min() < 0 or indices.max() >= height * width):
        raise ValueError(f"indices must lie in [0, {height * width - 1}]")
    silent = np.isnan(values)
    if not silent.any():
        return np.zeros(shape, dtype=bool)
    missing = np.zeros(height * width, dtype=bool)
    missing[indices[silent]] = True
    unsampled = np.ones(height * width, dtype=bool)
    unsampled[indices] = False
    # Euclidean: the chessboard transform takes half the time, but its ties cost the planner
    # 0.681x k-NN's RMSE at xi = 0.2 on the drive against 0.658x (measured before holes were
    # filled with the farther neighbour).
    nearest = ndimage.distance_transform_edt(unsampled.reshape(shape), return_distances=False, return_indices=True)
    # Outside the frame counts as a no-return, so that a region reaching the frame's edge keeps it.
    return _erode_3x3(missing.reshape(shape)[nearest[0], nearest[1]])


def _erode_3x3(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask``'s binary erosion by the 3 x 3 square, outside the frame counting as True:
    ``ndimage.binary_erosion(mask, structure=np.ones((3, 3), bool), border_value=1)`` exactly
    (the square is a row's 3 and then a column's 3), in 0.02 ms at 128 x 1024 against its
    0.69 ms (its generic structuring element; medians of 30, one core)."""
    across = mask.copy()
    across[:, 1:] &= mask[:, :-1]
    across[:, :-1] &= mask[:, 1:]
    eroded = across.copy()
    eroded[1:] &= across[:-1]
    eroded[:-1] &= across[1:]
    return eroded


def bring_forward(range_m: ArrayLike, no_return: ArrayLike, layout: RangeImageGeometry,
                  relative: ArrayLike) -> Prediction:
    """The previous frame's range image moved into the current sweep (see the module docstring).

    Parameters
    ----------
    range_m
        The previous frame's reconstructed range (H, W), metres, finite where ``no_return`` is False.
    no_return
        The previous frame's cells taken for no-returns (:func:`no_returns_from_samples`), bool (H, W).
    layout
        The sequence's range-image layout, the same for both frames (shape (H, W)).
    relative
        The previous sensor frame into the current one (:func:`relative_pose`).

    Returns
    -------
    Prediction
        The predicted range (NaN: no-return predicted) and which cells were landed on.

    Raises
    ------
    TypeError
        ``layout`` is no range-image geometry.
    ValueError
        Shapes that differ from the layout's, a range that is not finite and positive where a
        return is claimed, or ``relative`` not rigid.
    """
    if not isinstance(layout, RangeImageGeometry):
        raise TypeError(f"layout must be a RangeImageGeometry (a range-image sequence); got {type(layout).__name__}")
    shape = layout.shape
    range_m = np.asarray(range_m, dtype=np.float64)
    no_return = np.asarray(no_return, dtype=bool)
    if range_m.shape != shape or no_return.shape != shape:
        raise ValueError(f"range_m and no_return must have the layout's shape {shape}; "
                         f"got {range_m.shape} and {no_return.shape}")
    relative = check_pose(relative, name="relative")
    returned = ~no_return.ravel()
    flat_range = range_m.ravel()
    if not (np.isfinite(flat_range[returned]).all() and (flat_range[returned] > 0.0).all()):
        raise ValueError("range_m must be finite and > 0 wherever no_return is False")
    tables = _tables(layout)
    height, width = shape
    rotation, translation = relative[:3, :3], relative[:3, 3]

    # Every cell at once (no masked copies): a point where there was a return; a no-return a point
    # FAR_M away along its ray, which the translation does not turn (by under 1e-8 rad) and which
    # loses the z-buffer to any return.
    points = tables.directions @ rotation.T
    points *= np.where(returned, flat_range, FAR_M)[:, None]
    points += translation
    distance = np.sqrt(np.einsum("ij,ij->i", points, points))
    cells, inside = _cells(points, distance, layout, tables)
    best = np.full(height * width, np.inf)
    np.minimum.at(best, cells[inside], distance[inside])
    landed = np.isfinite(best)
    predicted = best
    predicted[~(best < 0.5 * FAR_M)] = np.nan  # nothing landed, or only a no-return's direction
    # A hole is mostly a disocclusion (a near surface moved off what lay behind it) or the gap a
    # near surface opens as it comes closer: the farther of its row neighbours is the better guess
    # (on the shared drive the planner's RMSE at xi = 0.2 was 0.606x k-NN's with it, 0.658x with
    # the nearer neighbour, before undecided no-returns were planned).
    filled = fill_from_nearest(predicted.reshape(shape), landed.reshape(shape), prefer="farther")
    return Prediction(range_m=filled, landed=landed.reshape(shape))


def _cells(points: NDArray[np.float64], distance: NDArray[np.float64], layout: RangeImageGeometry,
           tables: _LayoutTables) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """The flat cell of every point (azimuth column, the row whose elevation is nearest; 0 where
    outside) and which points lie in the field of view."""
    width = layout.shape[1]
    step = np.radians(layout.azimuth_step_deg)
    # In place where the operation allows it: at 128 x 1024 each full-image temporary is a
    # megabyte the allocator hands back fresh (the same operations, so the same bits).
    offset = np.arctan2(points[:, 1], points[:, 0])
    np.subtract(np.radians(layout.azimuth_max_deg), offset, out=offset)
    if width * layout.azimuth_step_deg >= 360.0 - 1e-9:  # a whole turn (an Ouster frame): azimuth wraps
        offset = _wrap_turn(offset)
    column = np.floor(np.divide(offset, step, out=offset), out=offset)
    inside = (column >= 0) & (column < width) & (distance > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        sine = np.divide(points[:, 2], distance)  # sin(elevation); the bounds are compared as -sines
    rank = np.searchsorted(tables.negative_sine_bounds, np.negative(sine, out=sine))
    cells = np.take(tables.row_order, rank)
    cells *= width
    column[~inside] = 0
    cells += column.astype(np.int64)
    return cells, inside


def _wrap_turn(offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.mod(offset, 2 pi)`` in place, bit for bit: within [-2 pi, 4 pi) (every offset of a
    layout whose first column lies within a turn of the x axis) it is one add or subtract of
    2 pi, exact as the remainder is (Sterbenz) or rounded as ``np.mod`` rounds it; 0.45 ms less
    than ``np.mod``'s division at 128 x 1024 (medians of 20, one core)."""
    turn = 2.0 * np.pi
    if not (offset.size and offset.min() >= -turn and offset.max() < 2.0 * turn):
        return np.mod(offset, turn, out=offset)
    shift = (offset < 0.0).astype(np.float64)
    shift -= offset >= turn
    shift *= turn
    offset += shift
    return offset


def fill_from_nearest(values: NDArray[np.float64], landed: NDArray[np.bool_], *,
                      prefer: str = "nearer") -> NDArray[np.float64]:
    """Each cell not landed on takes a value from the nearest landed cells of its row: with
    ``prefer="nearer"`` the nearer of the two (ties: the left one), with ``prefer="farther"`` the
    one of the two with the larger value (a NaN, a no-return, loses to a number); a row with none
    takes the nearest row that has one (ties: the upper)."""
    height, width = values.shape
    rows_with = landed.any(axis=1)
    if not rows_with.any():
        return np.full(values.shape, np.nan)
    columns = np.arange(width)
    left = np.maximum.accumulate(np.where(landed, columns, -1), axis=1)
    right = np.minimum.accumulate(np.where(landed, columns, width)[:, ::-1], axis=1)[:, ::-1]
    offsets = (np.arange(height) * width)[:, None]
    flat = values.ravel()
    # left <= width - 1 and right >= 0 always: one bound each to clamp (the other case is masked).
    if prefer == "farther":
        on_left = flat[np.maximum(left, 0) + offsets]
        on_left[left < 0] = np.nan
        on_right = flat[np.minimum(right, width - 1) + offsets]
        on_right[right >= width] = np.nan
        out = np.fmax(on_left, on_right, out=on_left)
        np.copyto(out, values, where=landed)
    elif prefer == "nearer":
        use_right = (left < 0) | ((right < width) & (right - columns < columns - left))
        out = flat[np.maximum(np.where(use_right, np.minimum(right, width - 1), left), 0) + offsets]
    else:
        raise ValueError(f"prefer must be 'nearer' or 'farther'; got {prefer!r}")
    if not rows_with.all():
        good = np.flatnonzero(rows_with)
        # The nearest row that has a landed cell, for each row (ties: the upper one).
        position = np.clip(np.searchsorted(good, np.arange(height)), 1, max(good.size - 1, 1))
        below, above = good[np.minimum(position, good.size - 1)], good[position - 1]
        nearest = np.where(np.abs(np.arange(height) - above) <= np.abs(below - np.arange(height)), above, below)
        out = out[nearest]
    return out


#: A gap between two frames longer than this (or a clock that runs back) is a scene cut.
MAX_FRAME_GAP_S = 0.5
#: A move between two frames farther than this (250 km/h at 10 Hz), or a turn beyond
#: MAX_FRAME_TURN_DEG, is a scene cut or a lost pose.
MAX_FRAME_STEP_M = 7.0
MAX_FRAME_TURN_DEG = 30.0


def predict_from_previous(previous: PreviousFrame | None, *, shape: tuple[int, int], pose_now: ArrayLike | None,
                          timestamp_now: float | None) -> tuple[Prediction | None, str]:
    """The current frame predicted from the frame loop's previous frame, or why it cannot be.

    Everything read here is what a receiver of the frames holds too: the previous reconstruction,
    the previous frame's samples (indices and values, for its no-returns), both poses and times,
    and the sequence's layout. Nothing of the current frame is read.

    Parameters
    ----------
    previous
        The frame before (None on a first frame).
    shape
        The current frame's (H, W).
    pose_now, timestamp_now
        The current frame's pose and time (the sensor's, known before it measures).

    Returns
    -------
    tuple
        ``(prediction, "")``, or ``(None, reason)`` with reason one of "first frame",
        "lost pose", "layout" (not a range image of this frame's shape) or "scene cut" (a time
        gap over MAX_FRAME_GAP_S, a clock that runs back, a move over MAX_FRAME_STEP_M or a turn
        over MAX_FRAME_TURN_DEG).
    """
    if previous is None:
        return None, "first frame"
    if previous.pose is None or pose_now is None:
        return None, "lost pose"
    layout = previous.geometry
    if not isinstance(layout, RangeImageGeometry) or layout.shape != tuple(shape) \
            or previous.depth.shape != tuple(shape):
        return None, "layout"
    if previous.timestamp is not None and timestamp_now is not None:
        gap = timestamp_now - previous.timestamp
        if not 0.0 < gap <= MAX_FRAME_GAP_S:
            return None, "scene cut"
    relative = relative_pose(previous.pose, pose_now)
    turn = np.degrees(np.arccos(np.clip((np.trace(relative[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
    if np.linalg.norm(relative[:3, 3]) > MAX_FRAME_STEP_M or turn > MAX_FRAME_TURN_DEG:
        return None, "scene cut"
    acquisition = previous.acquisition
    no_return = no_returns_from_samples((int(shape[0]), int(shape[1])), acquisition.indices, acquisition.values)
    range_m = previous.unit_offset + previous.unit_scale * np.asarray(previous.depth, dtype=np.float64)
    usable = np.isfinite(range_m) & (range_m > 0.0)
    no_return |= ~usable
    return bring_forward(np.where(no_return, 1.0, range_m), no_return, layout, relative), ""


__all__ = ["MAX_FRAME_GAP_S", "MAX_FRAME_STEP_M", "MAX_FRAME_TURN_DEG", "Prediction", "bring_forward", "fill_from_nearest",
           "no_returns_from_samples", "predict_from_previous", "relative_pose"]
