"""The KITTI calibration file: ``NAME: v1 v2 ...`` lines of row-major matrices.

KITTI's object benchmark writes P0-P3 (3x4 projection matrices of the rectified cameras),
R0_rect (3x3) and Tr_velo_to_cam, Tr_imu_to_velo (3x4). A LiDAR point X projects to camera
``c``'s image as ``y = P_c * R0_rect * Tr_velo_to_cam * X`` (homogeneous; R0_rect and
Tr_velo_to_cam padded to 4x4).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import CorruptFileError
from .pointcloud import StrPath, _existing

#: The matrices a KITTI object calibration file holds, with their shapes.
KITTI_MATRIX_SHAPES = {"P0": (3, 4), "P1": (3, 4), "P2": (3, 4), "P3": (3, 4), "R0_rect": (3, 3),
                       "Tr_velo_to_cam": (3, 4), "Tr_imu_to_velo": (3, 4)}
#: The largest calibration file read (a KITTI one is under 6 kB).
MAX_CALIBRATION_BYTES = 1 << 20
#: What a projection into camera ``c`` needs.
PROJECTION_MATRICES = ("R0_rect", "Tr_velo_to_cam")


@dataclass(frozen=True, eq=False)
class KittiCalibration:
    """The matrices of one calibration file (name -> float64 array of its KITTI shape)."""

    matrices: dict[str, NDArray[np.float64]]
    source: str = ""

    def matrix(self, name: str) -> NDArray[np.float64]:
        if name not in self.matrices:
            raise CorruptFileError(
                f"calibration file {self.source or '(in memory)'} has no {name} matrix; "
                f"it has {', '.join(self.matrices) or 'none'}"
            )
        return self.matrices[name]

    def velo_to_rect(self) -> NDArray[np.float64]:
        """4x4: LiDAR frame -> rectified camera frame (R0_rect * Tr_velo_to_cam, padded)."""
        r0 = np.eye(4)
        r0[:3, :3] = self.matrix("R0_rect")
        tr = np.eye(4)
        tr[:3, :] = self.matrix("Tr_velo_to_cam")
        return r0 @ tr

    def projection(self, camera: int = 2) -> NDArray[np.float64]:
        """3x4 P_camera of the rectified camera ``camera`` (0-3; 2 is the left colour camera)."""
        if camera not in (0, 1, 2, 3):
            raise ValueError(f"camera must be 0, 1, 2 or 3; got {camera!r}")
        return self.matrix(f"P{camera}")


def read_named_matrices(path: StrPath, shapes: Mapping[str, tuple[int, int]], *,
                        what: str) -> tuple[Path, dict[str, NDArray[np.float64]]]:
    """The ``NAME: v1 v2 ...`` lines of a KITTI calibration file whose names ``shapes`` lists,
    each as a float64 matrix of its shape; other lines (``calib_time: 09-Jan-2012 ...``, a
    tool's own additions) are skipped unread.

    Parameters
    ----------
    path
        The file.
    shapes
        The names to read, with the (rows, columns) of each.
    what
        What the file is, for messages ("KITTI calibration file").

    Returns
    -------
    tuple
        The file's path and ``{name: matrix}`` of the names found.

    Raises
    ------
    SceneNotFoundError
        The file does not exist.
    CorruptFileError
        It is larger than MAX_CALIBRATION_BYTES, not ASCII, a line has no colon, or a listed
        name holds a value that is not a number or the wrong count of finite numbers.
    """
    path = _existing(path, what=what)
    size = path.stat().st_size
    if size > MAX_CALIBRATION_BYTES:
        raise CorruptFileError(f"{what} {path} is {size} bytes; a calibration file is at most "
                               f"{MAX_CALIBRATION_BYTES} bytes")
    matrices = {}
    try:
        text = path.read_text(encoding="ascii")
    except UnicodeDecodeError as exc:
        raise CorruptFileError(f"{what} {path} is not ASCII text ({exc})") from exc
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        name, colon, values = line.partition(":")
        name = name.strip()
        if not colon:
            raise CorruptFileError(f"{what} {path}, line {number}: expected 'NAME: values'")
        shape = shapes.get(name)
        if shape is None:
            continue  # other tools add their own lines (e.g. Tr_cam_to_road): not ours to judge
        try:
            numbers = np.array([float(v) for v in values.split()], dtype=np.float64)
        except ValueError:
            raise CorruptFileError(f"{what} {path}: {name} holds a value that is not a number") from None
        if numbers.size != shape[0] * shape[1] or not np.isfinite(numbers).all():
            raise CorruptFileError(
                f"{what} {path}: {name} must hold {shape[0] * shape[1]} finite numbers "
                f"({shape[0]}x{shape[1]}); got {numbers.size}"
            )
        matrices[name] = numbers.reshape(shape)
    return path, matrices


def read_kitti_calibration(path: StrPath, *,
                           required: Iterable[str] = ("P2",) + PROJECTION_MATRICES) -> KittiCalibration:
    """Read a KITTI calibration file; a matrix named in ``required`` that is missing, or any
    matrix with the wrong number of values, is refused naming it."""
    path, matrices = read_named_matrices(path, KITTI_MATRIX_SHAPES, what="KITTI calibration file")
    calibration = KittiCalibration(matrices=matrices, source=str(path))
    for name in required:
        calibration.matrix(name)
    return calibration


__all__ = ["KITTI_MATRIX_SHAPES", "KittiCalibration", "read_kitti_calibration", "read_named_matrices"]
