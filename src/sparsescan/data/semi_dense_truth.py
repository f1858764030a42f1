"""KITTI-style semi-dense ground truth for a raw drive's frame, and the frame's sparse input.

KITTI's depth-completion ground truth (Uhrig et al., "Sparsity Invariant CNNs", 3DV 2017)
accumulates 11 sweeps around a frame with their poses and keeps the points that a stereo
reconstruction of the same frame agrees with. Without the stereo pair, this module does what the
sweeps alone allow:

1. every sweep ``j`` within ``radius`` frames of frame ``i`` is brought into frame ``i``'s
   velodyne frame (``inv(poses[i]) @ poses[j]``) and projected into the left colour camera with
   a z-buffer, one depth map per sweep;
2. the accumulated map keeps, per pixel, the nearest point of any sweep;
3. **occluded points are removed**: a point more than ``max(tolerance_m, tolerance x d)`` behind
   nearer accumulated points on both sides of it within ``reach`` pixels
   (:func:`sparsescan.visibility.hidden_returns`) is one another viewpoint saw past a
   foreground surface (the LiDAR above the camera sees behind an edge);
4. **disagreeing points are removed**: a point is kept only where at least ``min_support``
   sweeps have a point within that tolerance of it in its 3 x 3 neighbourhood (the sweep it
   came from counts), which drops moving objects (they are somewhere else in each sweep) and
   isolated stray returns.

What the devkit's ground truth adds that this cannot: the stereo consistency check (a point
that disagrees with the stereo disparity of the frame is dropped, which catches the rolling-
shutter and calibration errors of each sweep and the occlusions this two-sided test misses); the
moving objects (KITTI keeps them where stereo confirms the current sweep's points; here they are
dropped unless slow enough to agree across sweeps); and depth above the LiDAR's topmost beam
from stereo-consistent points of sweeps seen from afar. Each sweep is also taken as one instant
(the 0.1 s spin is not compensated), which smears points at ~1 m a sweep of driving in the
direction of travel.

The sparse input is frame ``i``'s own sweep, projected with the same z-buffer (KITTI's
``velodyne_raw``). :func:`kitti_crop` cuts both to the benchmark's 1216 x 352 (bottom rows,
centred columns).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .._validate import check_positive_real
from ..visibility import hidden_returns
from .camera import CameraGeometry
from .kitti_raw import KittiRawDrive
from .range_image import DEFAULT_MAX_RANGE_M

#: The depth-completion benchmark's image: the bottom 352 rows and the centre 1216 columns.
KITTI_CROP_SHAPE = (352, 1216)
#: Sweeps on each side of the frame accumulated (KITTI: 11 in all).
DEFAULT_RADIUS = 5
#: The largest radius accepted (the drive's frames bound it too).
MAX_RADIUS = 50


@dataclass(frozen=True)
class SemiDenseFrame:
    """One frame of the protocol: the sparse input and the semi-dense ground truth, metres (NaN = none).

    ``sweeps`` are the drive indices accumulated; ``removed_occluded`` and ``removed_unsupported``
    count the accumulated pixels each test removed.
    """

    sparse_m: np.ndarray
    truth_m: np.ndarray
    image_path: str | None
    frame: int
    sweeps: tuple[int, ...]
    removed_occluded: int
    removed_unsupported: int


def _geometry(drive: KittiRawDrive, shape: tuple[int, int]) -> CameraGeometry:
    calibration = drive.calibration
    return CameraGeometry(projection=calibration.projection(2), velo_to_rect=calibration.velo_to_rect(),
                          image_shape=shape)


def _zbuffer(geometry: CameraGeometry, xyz: NDArray[np.float64], max_depth_m: float) -> NDArray[np.float64]:
    """The nearest point's depth per pixel (NaN = none), pixels as :mod:`sparsescan.data.camera` rounds them."""
    height, width = geometry.shape
    u, v, w = geometry.project(xyz)
    col, row = np.floor(u + 0.5), np.floor(v + 0.5)
    keep = (w > 0) & (w <= max_depth_m) & (col >= 0) & (col < width) & (row >= 0) & (row < height)
    flat = row[keep].astype(np.int64) * width + col[keep].astype(np.int64)
    depth = np.full(height * width, np.inf)
    np.minimum.at(depth, flat, w[keep])
    depth[np.isinf(depth)] = np.nan
    return depth.reshape(height, width)


def _image_shape(drive: KittiRawDrive, frame: int) -> tuple[int, int]:
    from PIL import Image

    path = drive.image_path(frame)
    if path is None:
        raise ValueError(f"frame {frame} of {drive.path} has no image_02 view: its size sets the camera plane")
    with Image.open(path) as image:
        width, height = image.size
    return height, width


def semi_dense_frame(drive: KittiRawDrive, frame: int, *, radius: int = DEFAULT_RADIUS, reach: int = 4,
                     tolerance: float = 0.05, tolerance_m: float = 0.3, min_support: int = 2,
                     max_depth_m: float = DEFAULT_MAX_RANGE_M) -> SemiDenseFrame:
    """Frame ``frame`` of ``drive``: its sparse input and semi-dense ground truth (module notes).

    Parameters
    ----------
    drive : KittiRawDrive
        The drive.
    frame : int
        The frame's index in the drive.
    radius : int
        Sweeps on each side accumulated (those the drive holds), in [0, MAX_RADIUS].
    reach : int
        Pixels searched on each side by the occlusion test, in [1, MAX_REACH of
        :mod:`sparsescan.visibility`].
    tolerance : float
        Relative depth tolerance of both tests, in (0, 1).
    tolerance_m : float
        Its floor in metres, > 0.
    min_support : int
        Sweeps that must agree on a point, >= 1.
    max_depth_m : float
        Points farther are left out, > 0.

    Returns
    -------
    SemiDenseFrame
        The sparse input and the ground truth of the whole image (see :func:`kitti_crop`).

    Raises
    ------
    TypeError
        ``drive`` is no KittiRawDrive.
    ValueError
        An option out of range, or the frame has no image.
    """
    if not isinstance(drive, KittiRawDrive):
        raise TypeError(f"drive must be a KittiRawDrive; got {type(drive).__name__}")
    for name, value, low, high in (("radius", radius, 0, MAX_RADIUS),
                                   ("min_support", min_support, 1, 2 * MAX_RADIUS + 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
            raise ValueError(f"{name} must be an integer in [{low}, {high}]; got {value!r}")
    if not 0 < tolerance < 1:
        raise ValueError(f"tolerance must be in (0, 1); got {tolerance!r}")
    tolerance_m = check_positive_real(tolerance_m, name="tolerance_m")
    max_depth_m = check_positive_real(max_depth_m, name="max_depth_m")
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not 0 <= frame < len(drive):
        raise ValueError(f"frame must be an integer in [0, {len(drive) - 1}]; got {frame!r}")
    frame = int(frame)
    geometry = _geometry(drive, _image_shape(drive, frame))
    poses = drive.poses
    world_to_frame = np.linalg.inv(poses[frame])
    sweeps = tuple(range(max(0, frame - radius), min(len(drive), frame + radius + 1)))
    maps = []
    for j in sweeps:
        xyz = drive.points(j)[:, :3].astype(np.float64)
        relative = world_to_frame @ poses[j]
        moved = xyz @ relative[:3, :3].T + relative[:3, 3]
        maps.append(_zbuffer(geometry, moved, max_depth_m))
    stack = np.stack(maps)
    sparse = maps[sweeps.index(frame)]
    with warnings.catch_warnings():  # an all-NaN pixel (no sweep hit it) is expected: NaN, no warning
        warnings.simplefilter("ignore", RuntimeWarning)
        nearest = np.nanmin(stack, axis=0)
    accumulated = np.isfinite(nearest)
    slack = np.maximum(tolerance_m, tolerance * np.nan_to_num(nearest, nan=0.0))
    visible = accumulated & ~hidden_returns(nearest, reach=reach, tolerance=tolerance, tolerance_m=tolerance_m)
    support = np.zeros(nearest.shape, dtype=np.int64)
    for depth in maps:
        low = ndimage.minimum_filter(np.where(np.isfinite(depth), depth, np.inf), size=3, mode="nearest")
        high = ndimage.maximum_filter(np.where(np.isfinite(depth), depth, -np.inf), size=3, mode="nearest")
        # A sweep agrees when its 3 x 3 neighbourhood spans a depth within the slack of the point.
        support += (low <= nearest + slack) & (high >= nearest - slack)
    kept = visible & (support >= min_support)
    return SemiDenseFrame(sparse_m=sparse, truth_m=np.where(kept, nearest, np.nan),
                          image_path=None if drive.image_path(frame) is None else str(drive.image_path(frame)),
                          frame=frame, sweeps=sweeps, removed_occluded=int(np.count_nonzero(accumulated & ~visible)),
                          removed_unsupported=int(np.count_nonzero(visible & ~kept)))


def kitti_crop(image: np.ndarray) -> np.ndarray:
    """The depth-completion benchmark's 1216 x 352 crop of a full KITTI image (H, W[, C]): its
    bottom 352 rows and centre 1216 columns.

    Parameters
    ----------
    image : numpy.ndarray
        (H, W) or (H, W, C) with H >= 352 and W >= 1216.

    Returns
    -------
    numpy.ndarray
        The crop (a view).

    Raises
    ------
    ValueError
        When the image is smaller than the crop.
    """
    height, width = image.shape[:2]
    crop_height, crop_width = KITTI_CROP_SHAPE
    if height < crop_height or width < crop_width:
        raise ValueError(f"image must be at least {crop_width}x{crop_height}; got {width}x{height}")
    left = (width - crop_width) // 2
    return image[height - crop_height:, left:left + crop_width]


__all__ = ["DEFAULT_RADIUS", "KITTI_CROP_SHAPE", "MAX_RADIUS", "SemiDenseFrame", "kitti_crop", "semi_dense_frame"]
