"""A scan as a range image: rows are the sensor's beams, columns azimuth bins.

A scanning LiDAR's native grid is (beam, azimuth), and choosing which cells to fire is the
paper's sampling problem. Rows must be the beams, not equal elevation bins: a beam's apparent
elevation drifts with range (its laser sits off the rotation axis) by more than the beam spacing,
so elevation bins mix beams and leave rows empty. A KITTI file lists its points laser by laser,
each laser sweeping once round in azimuth, so :func:`recover_beams` finds where a sweep ends by
where the azimuth falls back (wraps); a file with a ring field gives the beams directly.

Each cell keeps the nearest return (the smallest range) of the points binned into it; cells
without a return are unknown. The way back (:class:`RangeImageGeometry`) turns a range per cell
into a point: the azimuth of the cell's centre, and the elevation of the cell's own return where
it has one (else interpolated along its beam), so a measured cell comes back within the azimuth
binning error, at most ``range * cos(elevation) * step / 2``.
"""

from __future__ import annotations

import math
from collections.abc import Sized
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import check_positive_int, check_positive_real
from ..scene import Scene
from .errors import DataError
from .pointcloud import PointCloud

#: The HDL-64E's rated range; ranges are normalised by it (unit_scale), farther points dropped.
DEFAULT_MAX_RANGE_M = 120.0
#: Default field of view: the front 90 degrees (the colour camera sees about +-41).
DEFAULT_FOV_DEG = (-45.0, 45.0)
#: A sweep ends where the azimuth falls back by more than this (within a sweep it only jitters).
DEFAULT_WRAP_DEG = 90.0
#: The most cells a range image may have.
MAX_CELLS = 1 << 26


def azimuth_deg(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """atan2(y, x) in degrees, [-180, 180]: 0 ahead (x), 90 to the left (y)."""
    return np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0]))


def recover_beams(xyz: ArrayLike, *, wrap_deg: float = DEFAULT_WRAP_DEG) -> NDArray[np.int64]:
    """The beam (sweep) of each point of a scan listed laser by laser: a new sweep starts where
    the azimuth falls back by more than ``wrap_deg`` degrees. Returns int64 ids 0, 1, ... in file
    order."""
    wrap_deg = check_positive_real(wrap_deg, name="wrap_deg")
    if wrap_deg >= 360.0:
        raise ValueError(f"wrap_deg must be in (0, 360); got {wrap_deg!r}")
    az = azimuth_deg(np.asarray(xyz, dtype=np.float64))
    starts = np.diff(az) < -wrap_deg
    return np.concatenate([[0], np.cumsum(starts)]).astype(np.int64)


def masked_cells(values: ArrayLike, mask: ArrayLike, shape: tuple[int, int], *,
                 name: str) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """(rows, cols, values) of the cells ``mask`` selects, both arrays checked to have ``shape``:
    what every geometry's way back to points starts from."""
    values = np.asarray(values, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if values.shape != shape or mask.shape != shape:
        raise ValueError(f"{name} and mask must have the geometry's shape {shape}; "
                         f"got {values.shape} and {mask.shape}")
    rows, cols = np.nonzero(mask)
    return rows, cols, values[rows, cols]


@dataclass(frozen=True, eq=False)
class RangeImageGeometry:
    """The beam layout: azimuth bins and the elevation of every cell (radians, (beams, columns)).

    Column 0 is the field of view's largest azimuth (the sensor's left), so the image reads as a
    camera beside it would see the scene; column j's centre is ``azimuth_max_deg - (j + 0.5) step``.

    ``points(range_m, mask)`` gives the sensor-frame points (K, 3) of the cells in ``mask``.
    """

    azimuth_max_deg: float
    azimuth_step_deg: float
    elevation_rad: np.ndarray
    kind: str = "range-image"
    #: A sequence's layout (:func:`fixed_layout`) fixes which beam (its place in the scan's
    #: order, :func:`recover_beams`) each row holds; a frame's own geometry leaves it None.
    beam_of_row: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.elevation_rad.shape

    def column_azimuth_deg(self) -> np.ndarray:
        return self.azimuth_max_deg - (np.arange(self.shape[1]) + 0.5) * self.azimuth_step_deg

    def points(self, range_m: ArrayLike, mask: ArrayLike) -> NDArray[np.float64]:
        rows, cols, r = masked_cells(range_m, mask, self.shape, name="range_m")
        phi = np.radians(self.column_azimuth_deg()[cols])
        theta = self.elevation_rad[rows, cols]
        return np.column_stack([r * np.cos(theta) * np.cos(phi), r * np.cos(theta) * np.sin(phi), r * np.sin(theta)])

    def crop(self, row0: int, col0: int, height: int, width: int) -> "RangeImageGeometry":
        return RangeImageGeometry(
            azimuth_max_deg=self.azimuth_max_deg - col0 * self.azimuth_step_deg,
            azimuth_step_deg=self.azimuth_step_deg,
            elevation_rad=self.elevation_rad[row0:row0 + height, col0:col0 + width].copy(),
        )


def fixed_layout(geometry: RangeImageGeometry, beam_of_row: ArrayLike) -> RangeImageGeometry:
    """A layout for a whole sequence from one frame's: the same azimuth bins, and each row at one
    elevation (the median of the row's cells), the same in every column.

    A frame's own geometry takes each cell's elevation from that frame's return, so it changes
    from frame to frame and, where a cell has no return, is interpolated from the returns beside
    it. A sequence needs a layout that is the sensor's, not the frame's: fixed, and known before
    anything is measured (a planner projects into it, a receiver rebuilds from it). One elevation
    per beam is the sensor's beam table; what it leaves out is the drift of a beam's apparent
    elevation with range (its laser sits off the rotation axis), so a point of a near surface comes
    back up to the laser's offset from where it was measured. The rows keep their beams: a frame
    orders its rows by each beam's median elevation in that frame, which for the lowest beams
    (on the road, a fraction of a degree apart) changes from frame to frame.

    Parameters
    ----------
    geometry
        A frame's range-image geometry.
    beam_of_row
        That frame's beam of each row (:attr:`RangeImage.beam_of_row`).

    Returns
    -------
    RangeImageGeometry
        The layout, its ``elevation_rad`` constant along each row.
    """
    if not isinstance(geometry, RangeImageGeometry):
        raise TypeError(f"geometry must be a RangeImageGeometry; got {type(geometry).__name__}")
    beams = np.array(beam_of_row, dtype=np.int64)
    if beams.shape != (geometry.shape[0],) or sorted(beams.tolist()) != list(range(geometry.shape[0])):
        raise ValueError(f"beam_of_row must be a permutation of the {geometry.shape[0]} rows; got shape {beams.shape}")
    rows = np.median(geometry.elevation_rad, axis=1)
    elevation = np.repeat(rows[:, None], geometry.shape[1], axis=1)
    elevation.setflags(write=False)
    beams.setflags(write=False)
    return RangeImageGeometry(azimuth_max_deg=geometry.azimuth_max_deg, azimuth_step_deg=geometry.azimuth_step_deg,
                              elevation_rad=elevation, beam_of_row=beams)


@dataclass(frozen=True, eq=False)
class RangeImage:
    """The binned scan: range (beams, columns) in metres (NaN = no return), the index of the point
    each cell kept (-1 = none), and the layout."""

    range_m: np.ndarray
    source_index: np.ndarray
    geometry: RangeImageGeometry
    beam_of_row: np.ndarray
    dropped_beyond_max_range: int
    points_outside_fov: int


def _check_fov(fov_deg: object) -> tuple[float, float]:
    if isinstance(fov_deg, (str, bytes)) or not isinstance(fov_deg, Sized) or len(fov_deg) != 2:
        raise ValueError(f"fov_deg must be a pair (azimuth_min, azimuth_max) in degrees; got {fov_deg!r}")
    low, high = (float(v) for v in fov_deg)  # type: ignore[attr-defined]  # a pair of reals (float() refuses else)
    if not (-180.0 <= low < high <= 180.0):
        raise ValueError(f"fov_deg must satisfy -180 <= azimuth_min < azimuth_max <= 180; got {fov_deg!r}")
    return low, high


def measured_azimuth_step_deg(xyz: NDArray[np.float64], beams: NDArray[np.int64]) -> float:
    """The sensor's azimuth step: the median positive step between successive points of a beam."""
    az = azimuth_deg(xyz)
    step = np.diff(az)
    same_beam = beams[1:] == beams[:-1]
    steps = step[same_beam & (step > 0) & (step < 5.0)]
    if steps.size == 0:
        raise DataError("cannot measure the azimuth step: no two successive points of a beam; give columns")
    return float(np.median(steps))


def bin_range_image(cloud: PointCloud, *, fov_deg: tuple[float, float] = DEFAULT_FOV_DEG, columns: int | None = None,
                    max_range_m: float = DEFAULT_MAX_RANGE_M, wrap_deg: float = DEFAULT_WRAP_DEG,
                    layout: RangeImageGeometry | None = None) -> RangeImage:
    """Bin ``cloud`` into a (beams, columns) range image over the azimuth field ``fov_deg``
    (closed: azimuths in [min, max] count, ``max`` in column 0 and ``min`` in the last).

    Beams come from the cloud's ring field, or else from its order (:func:`recover_beams`); rows
    are ordered by the beam's median elevation, highest first. ``columns`` defaults to the field
    of view divided by the measured azimuth step. Points farther than ``max_range_m`` are dropped
    (counted). A scan with no point in the field of view is refused.

    With ``layout`` (a sequence's, :func:`fixed_layout`) the azimuth bins and the geometry are
    the layout's (``fov_deg`` and ``columns`` must not be given beside it), and the scan must have
    as many beams as the layout has rows.
    """
    if not isinstance(cloud, PointCloud):
        raise TypeError(f"cloud must be a sparsescan PointCloud; got {type(cloud).__name__}")
    if layout is not None:
        if not isinstance(layout, RangeImageGeometry):
            raise TypeError(f"layout must be a RangeImageGeometry; got {type(layout).__name__}")
        if columns is not None or tuple(fov_deg) != DEFAULT_FOV_DEG:
            raise ValueError("give either layout or fov_deg/columns: a layout fixes the azimuth bins")
        columns = layout.shape[1]
        fov_deg = (layout.azimuth_max_deg - columns * layout.azimuth_step_deg, layout.azimuth_max_deg)
    low, high = _check_fov(fov_deg)
    max_range_m = check_positive_real(max_range_m, name="max_range_m")
    xyz = cloud.xyz
    beams = cloud.ring if cloud.ring is not None else recover_beams(xyz, wrap_deg=wrap_deg)
    _, beams = np.unique(beams, return_inverse=True)
    n_beams = int(beams.max()) + 1 if beams.size else 0
    if columns is None:
        columns = max(1, int(math.ceil((high - low) / measured_azimuth_step_deg(xyz, beams) - 1e-9)))
    columns = check_positive_int(columns, name="columns")
    if n_beams * columns > MAX_CELLS:
        raise ValueError(f"beams x columns must be at most {MAX_CELLS}; got {n_beams} x {columns}")
    step = (high - low) / columns

    rng = np.linalg.norm(xyz, axis=1)
    returned = rng > 0.0  # some sensors write (0, 0, 0) for a missing echo
    elevation = np.zeros_like(rng)
    elevation[returned] = np.arcsin(np.clip(xyz[returned, 2] / rng[returned], -1.0, 1.0))
    median_elevation = np.array([np.median(elevation[returned & (beams == b)]) if np.any(returned & (beams == b))
                                 else 0.0 for b in range(n_beams)])
    beam_of_row = np.argsort(-median_elevation, kind="stable")
    if layout is not None:
        if layout.shape[0] != n_beams:
            raise DataError(f"the scan {cloud.source or '(in memory)'} has {n_beams} beams; its sequence's layout "
                            f"has {layout.shape[0]} rows")
        if layout.beam_of_row is not None:
            beam_of_row = layout.beam_of_row
    row_of_beam = np.empty(n_beams, dtype=np.int64)
    row_of_beam[beam_of_row] = np.arange(n_beams)

    az = azimuth_deg(xyz)
    col = np.floor((high - az) / step).astype(np.int64)
    col[az == low] = columns - 1  # the field is closed: its far end belongs to the last bin
    in_fov = (col >= 0) & (col < columns) & returned
    near = rng <= max_range_m
    keep = np.flatnonzero(in_fov & near)
    if keep.size == 0:
        raise DataError(
            f"no point of the scan {cloud.source or '(in memory)'} lies in the field of view "
            f"fov_deg=({low:g}, {high:g}) within max_range_m={max_range_m:g}"
        )
    flat = row_of_beam[beams[keep]] * columns + col[keep]
    order = np.lexsort((rng[keep], flat))
    flat_sorted = flat[order]
    first = np.concatenate([[True], flat_sorted[1:] != flat_sorted[:-1]])
    chosen = keep[order[first]]
    cells = flat_sorted[first]

    range_m = np.full(n_beams * columns, np.nan)
    range_m[cells] = rng[chosen]
    source_index = np.full(n_beams * columns, -1, dtype=np.int64)
    source_index[cells] = chosen
    cell_elevation: np.ndarray = np.full(n_beams * columns, np.nan)
    cell_elevation[cells] = elevation[chosen]
    cell_elevation = cell_elevation.reshape(n_beams, columns)
    for row in range(n_beams):
        line = cell_elevation[row]
        known = np.isfinite(line)
        if known.all():
            continue
        if known.any():
            line[~known] = np.interp(np.flatnonzero(~known), np.flatnonzero(known), line[known])
        else:
            line[:] = median_elevation[beam_of_row[row]]
    geometry = RangeImageGeometry(azimuth_max_deg=high, azimuth_step_deg=step, elevation_rad=cell_elevation)
    if layout is not None:
        geometry = layout
    return RangeImage(
        range_m=range_m.reshape(n_beams, columns), source_index=source_index.reshape(n_beams, columns),
        geometry=geometry, beam_of_row=beam_of_row,
        dropped_beyond_max_range=int(np.count_nonzero(in_fov & ~near)),
        points_outside_fov=int(np.count_nonzero(~in_fov)),
    )


def range_image_scene(cloud: PointCloud, *, fov_deg: tuple[float, float] = DEFAULT_FOV_DEG, columns: int | None = None,
                      max_range_m: float = DEFAULT_MAX_RANGE_M, wrap_deg: float = DEFAULT_WRAP_DEG,
                      layout: RangeImageGeometry | None = None, name: str | None = None,
                      pose: ArrayLike | None = None, timestamp: float | None = None) -> Scene:
    """The range image of ``cloud`` (see :func:`bin_range_image`) as a Scene in metres.

    ``depth = range / max_range_m`` (``unit="m"``, ``unit_scale=max_range_m``); cells without a
    return are unknown. ``scene.geometry`` is the way back to points; ``scene.metadata`` records
    the fill share, the beams and what was dropped. ``layout`` fixes the azimuth bins and the
    geometry (a sequence's); ``pose`` and ``timestamp`` are the frame's (:class:`Scene`).
    """
    image = bin_range_image(cloud, fov_deg=fov_deg, columns=columns, max_range_m=max_range_m, wrap_deg=wrap_deg,
                            layout=layout)
    known = np.isfinite(image.range_m)
    original_valid = known.copy()
    original_valid.setflags(write=False)
    return Scene(
        depth=np.where(known, image.range_m / max_range_m, np.nan), valid=known,
        name=name or f"{cloud.source or 'scan'}#range", unit="m", unit_scale=float(max_range_m),
        geometry=image.geometry, pose=None if pose is None else np.asarray(pose, dtype=np.float64),
        timestamp=timestamp,
        metadata={
            "format": "range-image", "source": cloud.source, "original_valid": original_valid,
            "beams": int(known.shape[0]), "columns": int(known.shape[1]),
            "fov_deg": (image.geometry.azimuth_max_deg - known.shape[1] * image.geometry.azimuth_step_deg,
                        image.geometry.azimuth_max_deg),
            "azimuth_step_deg": image.geometry.azimuth_step_deg, "fill_share": float(known.mean()),
            "beams_from": "ring field" if cloud.ring is not None else "azimuth wraps",
            "dropped_beyond_max_range": image.dropped_beyond_max_range,
            "points_outside_fov": image.points_outside_fov,
            "encoding": "range (m) = unit_scale * depth; NaN = no return",
        },
    )


__all__ = ["DEFAULT_FOV_DEG", "DEFAULT_MAX_RANGE_M", "RangeImage", "RangeImageGeometry", "azimuth_deg",
           "bin_range_image", "fixed_layout", "measured_azimuth_step_deg", "range_image_scene", "recover_beams"]
