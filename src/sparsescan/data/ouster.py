"""An Ouster recording (a pcap of the sensor's UDP packets and its metadata JSON) as a sequence.

An Ouster sensor's frame is already a range image: one row per beam, one column per azimuth step
(1024 at 10 Hz), RANGE in millimetres with 0 for no return. The rows come staggered (each beam
fires at its own azimuth offset); "destaggered" they line up in azimuth. The packets are read by
the vendor's SDK (``ouster-sdk``, the optional extra ``pip install sparsescan[ouster]``):
``ouster.sdk.open_source(pcap, meta=[json])`` yields the frames, ``ouster.sdk.core.destagger``
lines the rows up. Nothing of the packet format is parsed here.

The layout is the sensor's own, the same for every frame: each row at its beam's altitude angle
(``beam_altitude_angles`` of the metadata) and column ``j`` at azimuth ``azimuth_max - (j + 1/2)
360/W`` (``azimuth_max`` read off the SDK's own per-cell directions, :func:`ouster_layout`).
The 15.8 mm between the lidar's origin and its beams' origin is left out of that layout (the
range image's way back to points is off by at most that).

A recording's poses, where there are any, are a KITTI-layout text file beside it
(``<pcap stem>_poses_kitti.txt``: 12 numbers a frame, the sensor-to-world 3 x 4); its times are
each frame's first valid column's timestamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..limits import MAX_FRAMES
from ..options import OptionsRecord, option
from ..scene import Scene
from .errors import CorruptFileError, DataError, SceneNotFoundError
from .range_image import DEFAULT_MAX_RANGE_M, RangeImageGeometry
from .range_sequence import kitti_pose_lines, read_text_lines

#: Bytes a line of a KITTI-layout poses file may take on average.
MAX_POSE_LINE_BYTES = 512
#: The largest metadata JSON read (a 128-beam sensor's is about 40 kB).
MAX_METADATA_BYTES = 1 << 22


def _sdk() -> Any:
    try:
        import ouster.sdk as sdk
        from ouster.sdk import core  # noqa: F401  (the submodule the reader uses)
    except ImportError:
        raise DataError("reading an Ouster recording needs the vendor's SDK: pip install sparsescan[ouster] "
                        "(or pip install ouster-sdk)") from None
    return sdk


def find_metadata(pcap: Path) -> Path:
    """The metadata JSON of ``pcap``: the JSON beside it whose name is the longest prefix of the
    pcap's (``OS-1-128_v2.3.0_1024x10.json`` for ``OS-1-128_v2.3.0_1024x10_lb_n3.pcap``)."""
    candidates = [path for path in pcap.parent.glob("*.json") if pcap.stem.startswith(path.stem)]
    if not candidates:
        raise SceneNotFoundError(f"Ouster recording {pcap}: no metadata JSON beside it whose name begins its "
                                 "name (give metadata=PATH)")
    return max(candidates, key=lambda path: len(path.stem))


def ouster_layout(sensor_info: Any) -> RangeImageGeometry:
    """The destaggered range image's layout of a sensor (its metadata as the SDK reads it).

    Parameters
    ----------
    sensor_info : ouster.sdk.core.SensorInfo
        The sensor's metadata.

    Returns
    -------
    RangeImageGeometry
        One row per beam at its altitude angle; the columns over the full turn.
    """
    core = _sdk().core
    height, width = int(sensor_info.format.pixels_per_column), int(sensor_info.format.columns_per_frame)
    if not (1 <= height <= 1024 and 1 <= width <= 1 << 16):
        raise CorruptFileError(f"Ouster metadata: {height} beams x {width} columns is not a sensor's layout")
    altitudes = np.asarray(sensor_info.beam_altitude_angles, dtype=np.float64)
    if altitudes.shape != (height,) or not np.isfinite(altitudes).all():
        raise CorruptFileError(f"Ouster metadata: beam_altitude_angles must be {height} finite angles")
    step = 360.0 / width
    # The SDK's own directions of the destaggered cells (at a far range, where the beams' offset
    # from the origin vanishes) give the azimuth of column 0.
    lut = core.XYZLut(sensor_info, use_extrinsics=False)
    far = np.full((height, width), 1_000_000, dtype=np.uint32)  # 1 km in mm
    xyz = lut(far)
    azimuth = np.degrees(np.arctan2(core.destagger(sensor_info, np.ascontiguousarray(xyz[:, :, 1])),
                                    core.destagger(sensor_info, np.ascontiguousarray(xyz[:, :, 0]))))
    centre = (np.arange(width) + 0.5) * step
    azimuth_max = float(np.degrees(np.angle(np.mean(np.exp(1j * np.radians(azimuth + centre))))))
    elevation = np.repeat(np.radians(altitudes)[:, None], width, axis=1)
    elevation.setflags(write=False)
    beams = np.arange(height, dtype=np.int64)
    beams.setflags(write=False)
    return RangeImageGeometry(azimuth_max_deg=azimuth_max, azimuth_step_deg=step, elevation_rad=elevation,
                              beam_of_row=beams)


@dataclass(frozen=True)
class _Frame:
    range_mm: NDArray[np.uint32]
    timestamp: float | None


class OusterRecording:
    """The frames of an Ouster pcap, destaggered, as range-image scenes in the sensor's layout.

    Parameters
    ----------
    pcap
        The packet capture.
    metadata
        Its metadata JSON (default: :func:`find_metadata`).

    Raises
    ------
    SceneNotFoundError
        The pcap or its metadata is missing.
    DataError
        The SDK is not installed, or cannot read the files (its message is kept).
    """

    def __init__(self, pcap: str | Path, *, metadata: str | Path | None = None) -> None:
        self.path = Path(pcap)
        if not self.path.is_file():
            raise SceneNotFoundError(f"Ouster recording not found: {self.path}")
        self.metadata_path = Path(metadata) if metadata is not None else find_metadata(self.path)
        if not self.metadata_path.is_file():
            raise SceneNotFoundError(f"Ouster metadata not found: {self.metadata_path}")
        if self.metadata_path.stat().st_size > MAX_METADATA_BYTES:
            raise CorruptFileError(f"Ouster metadata {self.metadata_path} is over {MAX_METADATA_BYTES} bytes")
        _sdk()

    def __repr__(self) -> str:
        return f"OusterRecording({str(self.path)!r}, frames={len(self)})"

    def _open(self) -> Any:
        try:
            return _sdk().open_source(str(self.path), meta=[str(self.metadata_path)])
        except (RuntimeError, ValueError, OSError) as exc:
            raise CorruptFileError(f"Ouster recording {self.path} with {self.metadata_path}: {exc}") from None

    def _lidar_frames(self) -> Any:
        """The SDK's frames in order (complete or not), at most MAX_FRAMES."""
        count = 0
        for frame_set in self._open():
            for frame in frame_set:
                if frame is None:
                    continue
                count += 1
                if count > MAX_FRAMES:
                    raise CorruptFileError(f"Ouster recording {self.path} holds more than {MAX_FRAMES} "
                                           "frames (sparsescan.limits.MAX_FRAMES)")
                yield frame

    @cached_property
    def sensor_info(self) -> Any:
        """The sensor's metadata as the SDK reads it."""
        source = self._open()
        return source.sensor_info[0]

    @cached_property
    def layout(self) -> RangeImageGeometry:
        """The recording's one range-image layout (:func:`ouster_layout`)."""
        return ouster_layout(self.sensor_info)

    def __len__(self) -> int:
        return self._count

    @cached_property
    def _count(self) -> int:
        return sum(1 for _ in self._lidar_frames())

    @cached_property
    def poses(self) -> NDArray[np.float64] | None:
        """Each frame's sensor-to-world transform (N, 4, 4) from ``<stem>_poses_kitti.txt``, or None."""
        path = self.path.with_name(f"{self.path.stem}_poses_kitti.txt")
        if not path.is_file():
            return None
        lines = read_text_lines(path, what="Ouster poses file", line_bytes=MAX_POSE_LINE_BYTES, count=len(self))
        return kitti_pose_lines(lines, where=str(path))

    def _range_mm(self, frame: Any) -> _Frame:
        core = _sdk().core
        range_mm = core.destagger(self.sensor_info, frame.field("RANGE"))
        times = np.asarray(frame.timestamp, dtype=np.int64)
        valid = times[times > 0]
        return _Frame(range_mm=np.asarray(range_mm), timestamp=float(valid[0]) * 1e-9 if valid.size else None)

    def frames(self, *, max_range_m: float = DEFAULT_MAX_RANGE_M) -> Any:
        """The frames in order as scenes (see :meth:`scene`)."""
        poses = self.poses
        for index, frame in enumerate(self._lidar_frames()):
            yield self._scene(self._range_mm(frame), index, None if poses is None else poses[index],
                              max_range_m=max_range_m)

    def scene(self, i: int, *, max_range_m: float = DEFAULT_MAX_RANGE_M) -> Scene:
        """Frame ``i`` as a range-image scene: range in [0, 1] of ``max_range_m`` (NaN: no return,
        or farther), in the recording's layout, with its pose (or None) and time."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= int(i) < len(self):
            raise IndexError(f"frame index must be an integer in [0, {len(self) - 1}]; got {i!r}")
        for index, frame in enumerate(self._lidar_frames()):
            if index == i:
                poses = self.poses
                return self._scene(self._range_mm(frame), index, None if poses is None else poses[index],
                                   max_range_m=max_range_m)
        raise IndexError(f"frame {i} vanished from {self.path}")  # the file changed while read

    def _scene(self, frame: _Frame, index: int, pose: NDArray[np.float64] | None, *, max_range_m: float) -> Scene:
        layout = self.layout
        if frame.range_mm.shape != layout.shape:
            raise CorruptFileError(f"Ouster recording {self.path}: frame {index} is {frame.range_mm.shape}; the "
                                   f"metadata's layout is {layout.shape}")
        range_m = frame.range_mm.astype(np.float64) / 1000.0
        known = (range_m > 0.0) & (range_m <= max_range_m)
        original_valid = known.copy()
        original_valid.setflags(write=False)
        return Scene(depth=np.where(known, range_m / max_range_m, np.nan), valid=known,
                     name=f"{self.path.stem}/{index:06d}", unit="m", unit_scale=float(max_range_m),
                     geometry=layout, pose=pose, timestamp=frame.timestamp,
                     metadata={"format": "range-image", "source": str(self.path), "original_valid": original_valid,
                               "beams": layout.shape[0], "columns": layout.shape[1],
                               "fill_share": float(known.mean()), "beams_from": "the sensor's metadata",
                               "encoding": "range (m) = unit_scale * depth; NaN = no return"})


def is_ouster_recording(path: Path) -> bool:
    """Whether ``path`` is a pcap (an Ouster recording's packets)."""
    return path.suffix.lower() == ".pcap"


@dataclass(frozen=True)
class OusterOptions(OptionsRecord):
    """The options of an Ouster recording's frames (``REC.pcap?max_range=80``)."""

    frame: int = option(0, help="The frame (in recording order) a single load takes.", check="nonnegative_int")
    max_range: float = option(DEFAULT_MAX_RANGE_M, help="The range (m) normalised depth 1 stands for.",
                              check="positive")


def load_ouster_frame(identifier: str, record: OusterOptions, data_dir: Path | None) -> Scene:
    """The scene family's load: frame ``record.frame`` of the recording ``identifier``."""
    recording = OusterRecording(Path(identifier).expanduser())
    if record.frame >= len(recording):
        raise ValueError(f"frame must be in [0, {len(recording)}) for {identifier!r}; got {record.frame}")
    return recording.scene(record.frame, max_range_m=record.max_range)


def count_ouster_frames(identifier: str, record: OusterOptions, data_dir: Path | None) -> int:
    """The scene family's frame count."""
    return len(OusterRecording(Path(identifier).expanduser()))


def ouster_frames(identifier: str, record: OusterOptions, data_dir: Path | None) -> Any:
    """The scene family's frames, read in one pass."""
    return OusterRecording(Path(identifier).expanduser()).frames(max_range_m=record.max_range)


__all__ = ["OusterOptions", "OusterRecording", "count_ouster_frames", "find_metadata", "is_ouster_recording",
           "load_ouster_frame", "ouster_frames", "ouster_layout"]
