"""A KITTI raw drive (the "synced + rectified" archive): its scans, poses, times and calibration.

The layout, as the archive unpacks (``<date>/<date>_drive_<NNNN>_sync/``)::

    <date>/calib_cam_to_cam.txt      R_rect_00, P_rect_00 .. P_rect_03 (rectified cameras)
    <date>/calib_velo_to_cam.txt     R, T: velodyne -> camera 0
    <date>/calib_imu_to_velo.txt     R, T: IMU (OXTS) -> velodyne
    <drive>/velodyne_points/data/<10 digits>.bin    float32 x, y, z, reflectance a point
    <drive>/velodyne_points/timestamps.txt          one line a sweep, "YYYY-MM-DD HH:MM:SS.fffffffff"
    <drive>/oxts/data/<10 digits>.txt               30 numbers: lat, lon, alt, roll, pitch, yaw, ...
    <drive>/image_02/data/<10 digits>.png           the left colour camera, rectified

Poses follow KITTI's devkit (``convertOxtsToPose``): a Mercator projection whose scale is taken
at the first frame's latitude (``scale = cos(lat0)``, earth radius 6 378 137 m), the rotation
``Rz(yaw) Ry(pitch) Rx(roll)``, every pose expressed relative to the first frame's IMU pose; the
velodyne's pose is that IMU pose composed with the IMU -> velodyne calibration,
``T_world_velo = T_world_imu inv(T_velo_imu)``. So the world frame is the first frame's IMU
frame (x forward, y left, z up), and the relative motion between two sweeps is
``inv(poses[j]) @ poses[i]`` (frame i's velodyne frame into frame j's).

A drive may hold only some of its frames (the shared test drive holds 0-19 of 447): the frames
are the scans present, in the order of their numbers; their times are the lines of the same
numbers in ``timestamps.txt``. The devkit takes the Mercator scale at the drive's first frame;
here it is the first frame present (the same frame when frame 0 is there, as in every archive).
"""

from __future__ import annotations

import math
import os
import re
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .calibration import KittiCalibration, read_named_matrices
from .errors import CorruptFileError, SceneNotFoundError
from .loader_checks import read_numbers
from .range_sequence import RangeSequence, list_frame_numbers, read_text_lines

#: The earth's radius of KITTI's devkit (WGS84's equatorial radius), metres.
EARTH_RADIUS_M = 6378137.0
#: Numbers on one OXTS line (oxts/dataformat.txt names them).
OXTS_VALUES = 30
#: The largest OXTS line file read (one line of 30 numbers is under 1 kB).
MAX_OXTS_BYTES = 1 << 16
#: Bytes a timestamps line may take on average ("2011-09-26 13:08:24.957314930" is 30).
MAX_TIMESTAMP_LINE_BYTES = 64
#: A frame's file name: ten digits.
FRAME_NAME = re.compile(r"^(\d{10})\.bin$")
#: Latitudes at which the Mercator projection is refused (it diverges at the poles).
MAX_ABS_LATITUDE_DEG = 85.0

_CAM_TO_CAM_SHAPES = {"R_rect_00": (3, 3), "P_rect_00": (3, 4), "P_rect_01": (3, 4), "P_rect_02": (3, 4),
                      "P_rect_03": (3, 4), "S_rect_02": (1, 2)}
_RIGID_SHAPES = {"R": (3, 3), "T": (3, 1)}


def _rigid(path: Path, *, what: str) -> NDArray[np.float64]:
    """The 4 x 4 transform of a calib_*_to_*.txt file (its R and T lines)."""
    path, matrices = read_named_matrices(path, _RIGID_SHAPES, what=what)
    missing = [name for name in _RIGID_SHAPES if name not in matrices]
    if missing:
        raise CorruptFileError(f"{what} {path} has no {' or '.join(missing)} line")
    transform = np.eye(4)
    transform[:3, :3] = matrices["R"]
    transform[:3, 3] = matrices["T"][:, 0]
    return transform


def oxts_to_poses(oxts: NDArray[np.float64]) -> NDArray[np.float64]:
    """IMU-to-world poses (N, 4, 4) from OXTS rows (N, >= 6: lat, lon, alt in degrees and metres,
    roll, pitch, yaw in radians), as KITTI's devkit computes them: the Mercator scale of the
    first row's latitude, ``R = Rz(yaw) Ry(pitch) Rx(roll)``, every pose relative to the first.

    Parameters
    ----------
    oxts
        The OXTS rows, float64 (N, K) with K >= 6 and N >= 1.

    Returns
    -------
    numpy.ndarray
        (N, 4, 4) float64; the first is the identity.

    Raises
    ------
    ValueError
        Not (N >= 1, K >= 6), not finite, or a latitude beyond +-85 degrees.
    """
    oxts = np.asarray(oxts, dtype=np.float64)
    if oxts.ndim != 2 or oxts.shape[0] < 1 or oxts.shape[1] < 6:
        raise ValueError(f"oxts must be (N >= 1, K >= 6) rows of lat, lon, alt, roll, pitch, yaw; got {oxts.shape}")
    if not np.isfinite(oxts[:, :6]).all():
        raise ValueError("oxts must hold finite lat, lon, alt, roll, pitch, yaw")
    lat, lon, alt, roll, pitch, yaw = (oxts[:, k] for k in range(6))
    if np.any(np.abs(lat) > MAX_ABS_LATITUDE_DEG):
        raise ValueError(f"oxts latitudes must be within +-{MAX_ABS_LATITUDE_DEG:g} degrees (Mercator)")
    scale = math.cos(math.radians(lat[0]))
    translation = np.column_stack([
        scale * np.radians(lon) * EARTH_RADIUS_M,
        scale * EARTH_RADIUS_M * np.log(np.tan(np.radians(90.0 + lat) / 2.0)),
        alt,
    ])
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    # R = Rz(yaw) Ry(pitch) Rx(roll), written out for all frames at once.
    rotation = np.empty((len(lat), 3, 3))
    rotation[:, 0, 0] = cy * cp
    rotation[:, 0, 1] = cy * sp * sr - sy * cr
    rotation[:, 0, 2] = cy * sp * cr + sy * sr
    rotation[:, 1, 0] = sy * cp
    rotation[:, 1, 1] = sy * sp * sr + cy * cr
    rotation[:, 1, 2] = sy * sp * cr - cy * sr
    rotation[:, 2, 0] = -sp
    rotation[:, 2, 1] = cp * sr
    rotation[:, 2, 2] = cp * cr
    absolute = np.tile(np.eye(4), (len(lat), 1, 1))
    absolute[:, :3, :3] = rotation
    absolute[:, :3, 3] = translation
    # inv(first) @ each, with the rigid inverse written out (exact to rounding).
    first_inv = np.eye(4)
    first_inv[:3, :3] = rotation[0].T
    first_inv[:3, 3] = -rotation[0].T @ translation[0]
    return np.einsum("ij,njk->nik", first_inv, absolute)


def parse_timestamp_seconds(text: str, *, where: str) -> float:
    """``YYYY-MM-DD HH:MM:SS.fffffffff`` (UTC, as KITTI writes it) as seconds since 1970."""
    try:
        nanoseconds = np.datetime64(text.strip().replace(" ", "T"), "ns").astype(np.int64)
    except ValueError:
        raise CorruptFileError(f"{where}: {text.strip()[:40]!r} is not a time 'YYYY-MM-DD HH:MM:SS.fff'") from None
    return float(nanoseconds) * 1e-9


class KittiRawDrive(RangeSequence):
    """One KITTI raw drive: ``len(drive)`` sweeps with their points, poses, times and calibration.

    Parameters
    ----------
    path
        The drive folder, ``<date>/<date>_drive_<NNNN>_sync``; the calibration files are read
        from its parent (the date folder), as the archive lays them out.

    Attributes
    ----------
    path : pathlib.Path
        The drive folder.
    frame_numbers : numpy.ndarray
        The file number of each frame (int64, increasing): frame ``i`` is
        ``velodyne_points/data/<frame_numbers[i]:010d>.bin``.

    Raises
    ------
    SceneNotFoundError
        The folder, its ``velodyne_points/data`` or the scans are missing.
    CorruptFileError
        A file in ``velodyne_points/data`` is not named ``<10 digits>.bin``, or there are more
        than MAX_FRAMES of them.

    Notes
    -----
    ``range_scene(i)`` is frame ``i`` as a range image in the drive's one layout
    (:class:`~sparsescan.data.range_sequence.RangeSequence`). Files are read when asked for (``points(i)`` reads one scan; ``poses`` reads every OXTS line
    once; ``timestamps`` the timestamps file once), each checked before it is read.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a str or os.PathLike; got {type(path).__name__}")
        path = Path(path)
        if not (path / "velodyne_points" / "data").is_dir():
            raise SceneNotFoundError(f"KITTI raw drive {path}: no velodyne_points/data folder "
                                     "(expected <date>/<date>_drive_<NNNN>_sync)")
        super().__init__(path, list_frame_numbers(path / "velodyne_points" / "data", FRAME_NAME,
                                                  what=f"KITTI raw drive {path}"))

    def _frame_file(self, folder: str, i: int, suffix: str) -> Path:
        return self.path / folder / "data" / f"{int(self.frame_numbers[i]):010d}{suffix}"

    def scan_path(self, i: int) -> Path:
        """Frame ``i``'s scan, ``velodyne_points/data/<10 digits>.bin``."""
        return self._frame_file("velodyne_points", i, ".bin")

    def image_path(self, i: int) -> Path | None:
        """Frame ``i``'s left colour image (``image_02``), or None where the drive lacks it."""
        path = self._frame_file("image_02", self._index(i), ".png")
        return path if path.is_file() else None

    @cached_property
    def timestamps(self) -> NDArray[np.float64]:
        """Each frame's sweep time (``velodyne_points/timestamps.txt``), seconds since 1970 (UTC), float64."""
        path = self.path / "velodyne_points" / "timestamps.txt"
        last = int(self.frame_numbers[-1])
        lines = read_text_lines(path, what=f"KITTI raw drive {self.path.name}: timestamps file",
                                line_bytes=MAX_TIMESTAMP_LINE_BYTES, count=last + 1)
        times = np.array([parse_timestamp_seconds(lines[n], where=f"{path}, line {n + 1}")
                          for n in self.frame_numbers.tolist()])
        if np.any(np.diff(times) <= 0.0):
            raise CorruptFileError(f"{path}: the frames' times must increase")
        times.setflags(write=False)
        return times

    @cached_property
    def oxts(self) -> NDArray[np.float64]:
        """Each frame's OXTS line (N, 30) float64 (``oxts/dataformat.txt`` names the columns)."""
        rows = np.empty((len(self), OXTS_VALUES))
        for i in range(len(self)):
            path = self._frame_file("oxts", i, ".txt")
            if not os.path.lexists(path):  # what is there but no regular file, read_numbers refuses by name
                raise SceneNotFoundError(f"KITTI raw drive {self.path}: no OXTS record oxts/data/{path.name}")
            rows[i] = read_numbers(path, count=OXTS_VALUES, max_bytes=MAX_OXTS_BYTES, what="OXTS record")
        rows.setflags(write=False)
        return rows

    @cached_property
    def calibration(self) -> KittiCalibration:
        """The drive's calibration, named as KITTI's object benchmark names it, so that
        :func:`sparsescan.data.camera.camera_scene` projects a scan with it:
        ``P0`` .. ``P3`` (the rectified cameras' ``P_rect_0c``, 3 x 4), ``R0_rect``
        (``R_rect_00``), ``Tr_velo_to_cam`` and ``Tr_imu_to_velo`` (3 x 4).
        ``velo_to_rect()`` is ``R_rect_00 [R T]`` and ``projection(2)`` is ``P_rect_02``."""
        date = self.path.parent
        what = "KITTI raw calibration file"
        cam_path, cam = read_named_matrices(date / "calib_cam_to_cam.txt", _CAM_TO_CAM_SHAPES, what=what)
        missing = [name for name in ("R_rect_00", "P_rect_02") if name not in cam]
        if missing:
            raise CorruptFileError(f"{what} {cam_path} has no {' or '.join(missing)} line")
        velo_to_cam = _rigid(date / "calib_velo_to_cam.txt", what=what)
        imu_to_velo = _rigid(date / "calib_imu_to_velo.txt", what=what)
        matrices = {f"P{c}": cam[f"P_rect_0{c}"] for c in range(4) if f"P_rect_0{c}" in cam}
        matrices.update({"R0_rect": cam["R_rect_00"], "Tr_velo_to_cam": velo_to_cam[:3].copy(),
                         "Tr_imu_to_velo": imu_to_velo[:3].copy()})
        return KittiCalibration(matrices=matrices, source=str(date))

    @cached_property
    def poses(self) -> NDArray[np.float64]:
        """Each frame's velodyne-to-world transform (N, 4, 4) float64 (world: the first frame's IMU frame)."""
        imu_to_velo = np.eye(4)
        imu_to_velo[:3, :] = self.calibration.matrix("Tr_imu_to_velo")
        oxts = self.oxts
        try:
            imu_poses = oxts_to_poses(oxts)
        except ValueError as exc:
            raise CorruptFileError(f"KITTI raw drive {self.path}: {exc}") from None
        # The file's R is orthonormal only to its 7 digits: the exact inverse, not the transpose.
        poses = imu_poses @ np.linalg.inv(imu_to_velo)
        poses.setflags(write=False)
        return poses


def is_kitti_raw_drive(path: Path) -> bool:
    """Whether ``path`` is laid out as a KITTI raw drive (``velodyne_points/data`` and ``oxts``)."""
    return (path / "velodyne_points" / "data").is_dir() and (path / "oxts").is_dir()


__all__ = ["EARTH_RADIUS_M", "is_kitti_raw_drive", "KittiRawDrive", "oxts_to_poses", "parse_timestamp_seconds"]
