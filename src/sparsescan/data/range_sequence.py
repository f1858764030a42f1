"""What the scan sequences on disk share (a KITTI raw drive, a KITTI odometry sequence): numbered
scans in one folder, read one at a time, binned into one range-image layout for all frames.

A subclass says where frame ``i``'s scan is (:meth:`RangeSequence.scan_path`) and gives its
``poses`` (N, 4, 4 or None) and ``timestamps`` (N seconds); this class lists the scans, checks
frame indices, reads the scans and makes each frame's scene in the sequence's layout.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..files import FileRefusedError, read_input
from ..limits import MAX_FRAMES
from ..options import OptionsRecord, option
from ..scene import Scene, check_pose
from .errors import CorruptFileError, SceneNotFoundError
from .pointcloud import PointCloud, read_kitti_bin, read_kitti_bin_array
from .range_image import (DEFAULT_FOV_DEG, DEFAULT_MAX_RANGE_M, RangeImageGeometry, bin_range_image, fixed_layout,
                          range_image_scene)


def read_text_lines(path: Path, *, what: str, line_bytes: int, count: int) -> list[str]:
    """The first ``count`` lines of an ASCII text file with a line per frame; its size is checked
    (at most ``line_bytes`` a line on average, MAX_FRAMES lines) before it is read, and a
    file with fewer lines is refused."""
    try:  # a regular file of a bounded size, never a pipe or device (sparsescan.files)
        data = read_input(path, what=what, max_bytes=line_bytes * MAX_FRAMES)
    except FileRefusedError as exc:
        raise (SceneNotFoundError if exc.reason == "missing" else CorruptFileError)(str(exc)) from None
    try:
        lines = data.decode("ascii").splitlines()
    except UnicodeDecodeError as exc:
        raise CorruptFileError(f"{what} {path} is not ASCII text ({exc})") from exc
    if len(lines) < count:
        raise CorruptFileError(f"{what} {path} has {len(lines)} lines; {count} frames need {count}")
    return lines[:count]


def finite_numbers(line: str, *, count: int, where: str) -> list[float]:
    """The ``count`` finite numbers of a text line, or a CorruptFileError naming ``where``."""
    try:
        values = [float(v) for v in line.split()]
    except ValueError:
        raise CorruptFileError(f"{where}: a value is not a number") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise CorruptFileError(f"{where}: expected {count} finite numbers; got {len(values)}")
    return values


def kitti_pose_lines(lines: list[str], *, where: str) -> NDArray[np.float64]:
    """Poses written as KITTI writes them, 12 numbers a line (a 3 x 4 row-major transform), as
    checked rigid (N, 4, 4) float64, read-only."""
    poses = np.empty((len(lines), 4, 4))
    for n, line in enumerate(lines):
        pose = np.eye(4)
        pose[:3] = np.reshape(finite_numbers(line, count=12, where=f"{where}, line {n + 1}"), (3, 4))
        try:
            poses[n] = check_pose(pose, name=f"{where}, line {n + 1}")
        except ValueError as exc:
            raise CorruptFileError(str(exc)) from None
    poses.setflags(write=False)
    return poses


def list_frame_numbers(folder: Path, pattern: re.Pattern[str], *, what: str) -> NDArray[np.int64]:
    """The numbers of the scans in ``folder`` (names matching ``pattern``, its group 1 the number),
    increasing; more than MAX_FRAMES, none, or a file of another name is refused."""
    if not folder.is_dir():
        raise SceneNotFoundError(f"{what}: no folder {folder}")
    numbers: list[int] = []
    with os.scandir(folder) as entries:
        for entry in entries:
            if len(numbers) >= MAX_FRAMES:
                raise CorruptFileError(f"{what}: {folder} holds more than {MAX_FRAMES} scans "
                                       "(sparsescan.limits.MAX_FRAMES)")
            match = pattern.match(entry.name)
            if match is None:
                raise CorruptFileError(f"{what}: {folder / entry.name} is not a scan named as "
                                       f"{pattern.pattern!r}")
            numbers.append(int(match.group(1)))
    if not numbers:
        raise SceneNotFoundError(f"{what}: {folder} holds no scan")
    frame_numbers = np.array(sorted(numbers), dtype=np.int64)
    frame_numbers.setflags(write=False)
    return frame_numbers


class RangeSequence:
    """Numbered scans of one sensor with their poses and times (a base: see the module docstring).

    Attributes
    ----------
    path : pathlib.Path
        The sequence's folder.
    frame_numbers : numpy.ndarray
        The file number of each frame (int64, increasing).
    """

    path: Path
    frame_numbers: NDArray[np.int64]

    def __init__(self, path: Path, frame_numbers: NDArray[np.int64]) -> None:
        self.path = path
        self.frame_numbers = frame_numbers
        self._layouts: dict[tuple[tuple[float, float], int | None], RangeImageGeometry] = {}

    def __len__(self) -> int:
        return int(self.frame_numbers.size)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({str(self.path)!r}, frames={len(self)})"

    def _index(self, i: object) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < len(self):
            raise IndexError(f"frame index must be an integer in [0, {len(self) - 1}]; got {i!r}")
        return int(i)

    def scan_path(self, i: int) -> Path:
        """Where frame ``i``'s scan is (the subclass's layout)."""
        raise NotImplementedError

    @property
    def poses(self) -> NDArray[np.float64] | None:
        """Each frame's sensor-to-world transform (N, 4, 4), or None (the subclass's)."""
        raise NotImplementedError

    @property
    def timestamps(self) -> NDArray[np.float64]:
        """Each frame's time in seconds (the subclass's)."""
        raise NotImplementedError

    def points(self, i: int) -> NDArray[np.float32]:
        """Frame ``i``'s scan: (K, 4) float32 x, y, z (metres, sensor frame), reflectance."""
        return read_kitti_bin_array(self.scan_path(self._index(i)))

    def cloud(self, i: int) -> PointCloud:
        """Frame ``i``'s scan as a :class:`PointCloud` (file order kept, so its beams can be recovered)."""
        return read_kitti_bin(self.scan_path(self._index(i)))

    def range_layout(self, *, fov_deg: tuple[float, float] = DEFAULT_FOV_DEG,
                     columns: int | None = None) -> RangeImageGeometry:
        """The sequence's one range-image layout (:func:`~sparsescan.data.range_image.fixed_layout`):
        the beams and azimuth bins of its first frame, each row at its median elevation there.

        Parameters
        ----------
        fov_deg
            The horizontal field of view (MIN, MAX) in degrees.
        columns
            Azimuth bins (default: the field of view over the first scan's azimuth step).

        Returns
        -------
        RangeImageGeometry
            The layout every frame of the sequence is binned into.
        """
        key = (tuple(float(v) for v in fov_deg), columns)
        if key not in self._layouts:
            first = bin_range_image(self.cloud(0), fov_deg=fov_deg, columns=columns)
            self._layouts[key] = fixed_layout(first.geometry, first.beam_of_row)  # type: ignore[index]
        return self._layouts[key]  # type: ignore[index]

    def range_scene(self, i: int, *, fov_deg: tuple[float, float] = DEFAULT_FOV_DEG, columns: int | None = None,
                    max_range_m: float = DEFAULT_MAX_RANGE_M) -> Scene:
        """Frame ``i`` as a range-image scene in the sequence's layout, with its pose and time.

        Parameters
        ----------
        i
            The frame, 0 .. len - 1.
        fov_deg, columns
            The layout's field of view and azimuth bins (:meth:`range_layout`).
        max_range_m
            The range that normalised depth 1 stands for, in metres.

        Returns
        -------
        Scene
            Range in [0, 1] (NaN where no return), ``pose`` (or None) and ``timestamp`` in s.
        """
        i = self._index(i)
        layout = self.range_layout(fov_deg=fov_deg, columns=columns)
        poses = self.poses
        return range_image_scene(self.cloud(i), layout=layout, max_range_m=max_range_m,
                                 name=f"{self.path.name}/{self.scan_path(i).stem}",
                                 pose=None if poses is None else poses[i], timestamp=float(self.timestamps[i]))


@dataclass(frozen=True)
class RangeSequenceOptions(OptionsRecord):
    """The options of a scan sequence's frames (``DRIVE?fov=-90,90&columns=1000&max_range=80``)."""

    frame: int = option(0, help="The frame (in file order) a single load takes.", check="nonnegative_int")
    fov: tuple[float, float] = option(DEFAULT_FOV_DEG, help="Horizontal field of view MIN,MAX in degrees.")
    columns: int | None = option(None, help="Azimuth bins (default: the field of view over the first scan's step).",
                                 check="positive_int", optional=True)
    max_range: float = option(DEFAULT_MAX_RANGE_M, help="The range (m) normalised depth 1 stands for.",
                              check="positive")


def sequence_loaders(reader: Callable[[Path], RangeSequence]) -> tuple[
        Callable[[str, RangeSequenceOptions, Path | None], Scene],
        Callable[[str, RangeSequenceOptions, Path | None], int],
        Callable[[str, RangeSequenceOptions, Path | None], Iterator[Scene]]]:
    """A scene family's ``load``, ``frame_count`` and ``frames`` for the sequences ``reader`` opens."""

    def scene(sequence: RangeSequence, i: int, record: RangeSequenceOptions) -> Scene:
        return sequence.range_scene(i, fov_deg=record.fov, columns=record.columns, max_range_m=record.max_range)

    def load(identifier: str, record: RangeSequenceOptions, data_dir: Path | None) -> Scene:
        sequence = reader(Path(identifier).expanduser())
        if record.frame >= len(sequence):
            raise ValueError(f"frame must be in [0, {len(sequence)}) for {identifier!r}; got {record.frame}")
        return scene(sequence, record.frame, record)

    def count(identifier: str, record: RangeSequenceOptions, data_dir: Path | None) -> int:
        return len(reader(Path(identifier).expanduser()))

    def frames(identifier: str, record: RangeSequenceOptions, data_dir: Path | None) -> Iterator[Scene]:
        sequence = reader(Path(identifier).expanduser())  # one reader: the layout is made once
        for i in range(len(sequence)):
            yield scene(sequence, i, record)

    return load, count, frames


__all__ = ["RangeSequence", "RangeSequenceOptions", "finite_numbers", "kitti_pose_lines", "list_frame_numbers",
           "read_text_lines", "sequence_loaders"]
