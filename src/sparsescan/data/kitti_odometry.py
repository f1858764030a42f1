"""A KITTI odometry sequence: ``sequences/NN`` with its scans, poses, times and calibration.

The layout, as the odometry benchmark unpacks::

    <root>/sequences/NN/velodyne/<6 digits>.bin   float32 x, y, z, reflectance a point
    <root>/sequences/NN/calib.txt                 P0 .. P3 (3 x 4), Tr (3 x 4: velodyne -> camera 0)
    <root>/sequences/NN/times.txt                 one line a frame: seconds since the sequence began
    <root>/poses/NN.txt                           one line a frame: 12 numbers, camera 0's pose in the
                                                  first frame's camera 0 (3 x 4, row major)

The poses are the left camera's; the velodyne's is ``inv(Tr) pose Tr`` (world: the first frame's
velodyne frame). The benchmark gives poses for sequences 00-10 only: a sequence without its
poses file has none (a temporal sampler then falls back to the k-NN sampler).
"""

from __future__ import annotations

import math
import os
import re
from functools import cached_property
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..limits import MAX_FRAMES
from ..scene import check_pose
from .calibration import read_named_matrices
from .errors import CorruptFileError, SceneNotFoundError
from .range_sequence import RangeSequence, finite_numbers, kitti_pose_lines, list_frame_numbers, read_text_lines

#: A frame's file name: six digits.
FRAME_NAME = re.compile(r"^(\d{6})\.bin$")
#: Bytes a line of times.txt or of a poses file may take on average (a pose line is about 200).
MAX_LINE_BYTES = 512


class KittiOdometrySequence(RangeSequence):
    """One KITTI odometry sequence: ``len(sequence)`` scans with their times, poses and calibration.

    Parameters
    ----------
    path
        The sequence folder ``<root>/sequences/NN``; its poses are read from ``<root>/poses/NN.txt``.

    Attributes
    ----------
    path : pathlib.Path
        The sequence folder.
    frame_numbers : numpy.ndarray
        The file number of each frame: 0 .. N - 1.

    Raises
    ------
    SceneNotFoundError
        The folder, its ``velodyne`` folder or the scans are missing.
    CorruptFileError
        A file in ``velodyne`` is not named ``<6 digits>.bin``, the scans are not numbered from
        000000 without a gap, or there are more than MAX_FRAMES of them.

    Notes
    -----
    ``range_scene(i)`` is frame ``i`` as a range image in the sequence's one layout
    (:class:`~sparsescan.data.range_sequence.RangeSequence`).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a str or os.PathLike; got {type(path).__name__}")
        path = Path(path)
        numbers = list_frame_numbers(path / "velodyne", FRAME_NAME, what=f"KITTI odometry sequence {path}")
        if numbers[-1] != len(numbers) - 1:
            raise CorruptFileError(f"KITTI odometry sequence {path}: the scans must be numbered 000000 .. "
                                   f"{len(numbers) - 1:06d} without a gap (times and poses are by line)")
        super().__init__(path, numbers)

    def scan_path(self, i: int) -> Path:
        """Frame ``i``'s scan, ``velodyne/<6 digits>.bin``."""
        return self.path / "velodyne" / f"{i:06d}.bin"

    @cached_property
    def velo_to_cam(self) -> NDArray[np.float64]:
        """``Tr`` of calib.txt as 4 x 4: velodyne -> camera 0."""
        path, matrices = read_named_matrices(self.path / "calib.txt", {"Tr": (3, 4)},
                                             what="KITTI odometry calibration file")
        if "Tr" not in matrices:
            raise CorruptFileError(f"KITTI odometry calibration file {path} has no Tr line")
        transform = np.eye(4)
        transform[:3] = matrices["Tr"]
        return transform

    @cached_property
    def timestamps(self) -> NDArray[np.float64]:
        """Each frame's time (times.txt), seconds since the sequence began, float64."""
        path = self.path / "times.txt"
        lines = read_text_lines(path, what="KITTI odometry times file", line_bytes=MAX_LINE_BYTES, count=len(self))
        times = np.array([finite_numbers(line, count=1, where=f"{path}, line {n + 1}")[0]
                          for n, line in enumerate(lines)])
        if np.any(np.diff(times) <= 0.0):
            raise CorruptFileError(f"{path}: the frames' times must increase")
        times.setflags(write=False)
        return times

    @property
    def poses_path(self) -> Path:
        """Where the sequence's poses are: ``<root>/poses/NN.txt``."""
        return self.path.parent.parent / "poses" / f"{self.path.name}.txt"

    @cached_property
    def poses(self) -> NDArray[np.float64] | None:
        """Each frame's velodyne-to-world transform (N, 4, 4) (world: the first frame's velodyne
        frame), or None where the sequence has no poses file."""
        path = self.poses_path
        if not path.is_file():
            return None
        lines = read_text_lines(path, what="KITTI odometry poses file", line_bytes=MAX_LINE_BYTES, count=len(self))
        cameras = kitti_pose_lines(lines, where=str(path))
        tr = self.velo_to_cam
        poses = np.linalg.inv(tr) @ cameras @ tr
        for n, pose in enumerate(poses):
            try:
                check_pose(pose, name=f"{path}, line {n + 1} (in the velodyne's frame)")
            except ValueError as exc:
                raise CorruptFileError(str(exc)) from None
        poses.setflags(write=False)
        return poses


def is_odometry_sequence(path: Path) -> bool:
    """Whether ``path`` is laid out as an odometry sequence (a ``velodyne`` folder and a ``times.txt``)."""
    return (path / "velodyne").is_dir() and (path / "times.txt").is_file()


__all__ = ["KittiOdometrySequence", "is_odometry_sequence"]
