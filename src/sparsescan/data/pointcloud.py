"""Point clouds in and out: KITTI ``.bin``, PLY (plyfile) and PCD (pypcd4).

A :class:`PointCloud` holds points in the sensor's frame (metres), in the order the file lists
them (a KITTI scan lists its points laser by laser, each sweeping in azimuth, which is what
:func:`sparsescan.data.range_image.recover_beams` reads the beams from), with the optional
per-point reflectance and ring (beam) fields.

PLY is read and written with plyfile and PCD read with pypcd4, not parsers of our own. Only the
element/point count of their headers is looked at here first, so that a header announcing more
points than the file can hold, or more than :data:`MAX_POINTS`, is refused before any memory is
allocated for it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A file path as the readers take it.
StrPath = str | os.PathLike[str]

from ..extras import MissingExtraError, import_extra
from ..files import written_output
from ..limits import MAX_POINT_CLOUD_FILE_BYTES, MAX_POINTS  # the most points a cloud may hold (docs/limits.md)
from .errors import CorruptFileError, DataError
from .loader_checks import _existing_file

#: Bytes per point of a KITTI Velodyne ``.bin``: float32 x, y, z, reflectance, little-endian.
KITTI_BIN_POINT_BYTES = 16
#: Field names accepted for the reflectance and the ring (beam) of a point.
REFLECTANCE_FIELDS = ("intensity", "reflectance", "remission")
RING_FIELDS = ("ring", "beam", "laser_id")


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points (N, 3) float64 in metres in the sensor frame, in file order.

    ``reflectance`` (N,) float64 or None; ``ring`` (N,) int64 beam index or None (the file had no
    ring field; recover it from the order with ``recover_beams``).
    """

    xyz: NDArray[np.float64]
    reflectance: NDArray[np.float64] | None = None
    ring: NDArray[np.int64] | None = None
    source: str = ""
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        xyz = np.asarray(self.xyz, dtype=np.float64)
        if xyz.ndim != 2 or xyz.shape[1] != 3:
            raise ValueError(f"xyz must have shape (N, 3); got {xyz.shape}")
        if xyz.shape[0] > MAX_POINTS:
            raise ValueError(f"a point cloud may hold at most {MAX_POINTS} points; got {xyz.shape[0]}")
        bad = ~np.isfinite(xyz).all(axis=1)
        if bad.any():
            where = f" in {self.source}" if self.source else ""
            raise CorruptFileError(
                f"point {int(np.flatnonzero(bad)[0])}{where} has a NaN or infinite coordinate "
                f"({int(bad.sum())} such points); every x, y, z must be finite"
            )
        xyz.setflags(write=False)
        object.__setattr__(self, "xyz", xyz)
        for name, dtype in (("reflectance", np.float64), ("ring", np.int64)):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.asarray(value).astype(dtype)
            if value.shape != (xyz.shape[0],):
                raise ValueError(f"{name} must have shape ({xyz.shape[0]},); got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


def _existing(path: object, *, what: str) -> Path:
    return _existing_file(path, what=what, max_bytes=MAX_POINT_CLOUD_FILE_BYTES)  # type: ignore[arg-type]


def _check_count(count: int, *, path: Path, what: str) -> int:
    if count > MAX_POINTS:
        raise CorruptFileError(f"{what} {path} announces {count} points; at most {MAX_POINTS} are accepted")
    return count


# --------------------------------------------------------------------------------------------
# KITTI .bin


def read_kitti_bin(path: StrPath) -> PointCloud:
    """A KITTI Velodyne scan: float32 (x, y, z, reflectance) per point, little-endian, metres.

    A file whose size is not a multiple of 16 bytes, or holding a NaN or infinite coordinate, is
    refused with a :class:`CorruptFileError` naming it.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PointCloud
        The points (N, 3) in metres, with reflectance and ring where the file has them.

    Raises
    ------
    SceneNotFoundError
        When the file does not exist.
    CorruptFileError
        When it cannot be read as announced, or announces more than MAX_POINTS points.
    DataError
        When the reader's package (plyfile, pypcd4) is missing, or the file type is unknown.
    TypeError
        When ``path`` is neither a str nor an os.PathLike.
    """
    raw = read_kitti_bin_array(path).astype(np.float64)
    return PointCloud(xyz=raw[:, :3], reflectance=raw[:, 3], source=str(path),
                      metadata={"format": "kitti-bin"})


def read_kitti_bin_array(path: StrPath) -> NDArray[np.float32]:
    """A KITTI Velodyne scan as the file holds it: (N, 4) float32 x, y, z (metres), reflectance;
    what :func:`read_kitti_bin` reads, with the same checks (the size before anything is read: a
    multiple of 16 bytes, not empty, at most MAX_POINTS points; then finite coordinates) and
    the same errors (:class:`SceneNotFoundError`, :class:`CorruptFileError`)."""
    path = _existing(path, what="KITTI .bin scan")
    size = path.stat().st_size
    if size % KITTI_BIN_POINT_BYTES:
        raise CorruptFileError(
            f"KITTI .bin scan {path} is {size} bytes, not a multiple of {KITTI_BIN_POINT_BYTES} "
            f"(float32 x, y, z, reflectance per point): truncated or not a Velodyne scan"
        )
    count = _check_count(size // KITTI_BIN_POINT_BYTES, path=path, what="KITTI .bin scan")
    if count == 0:
        raise CorruptFileError(f"KITTI .bin scan {path} is empty")
    raw = np.fromfile(path, dtype="<f4", count=count * 4).reshape(count, 4).astype(np.float32, copy=False)
    bad = ~np.isfinite(raw[:, :3]).all(axis=1)
    if bad.any():
        raise CorruptFileError(
            f"point {int(np.flatnonzero(bad)[0])} in {path} has a NaN or infinite coordinate "
            f"({int(bad.sum())} such points); every x, y, z must be finite"
        )
    return raw


# --------------------------------------------------------------------------------------------
# PLY and PCD (headers counted first, then read with the libraries)


def _header_text(path: Path, *, end: bytes, what: str, limit: int = 1 << 16) -> str:
    with open(path, "rb") as handle:
        head = handle.read(limit)
    stop = head.find(end)
    if stop < 0:
        raise CorruptFileError(f"{what} {path} has no complete header (no {end.decode().strip()!r} line)")
    return head[:stop].decode("latin-1")


def _ply_vertex_count(path: Path) -> int:
    header = _header_text(path, end=b"end_header", what="PLY file")
    match = re.search(r"^element\s+vertex\s+(\d+)\s*$", header, flags=re.MULTILINE)
    if match is None:
        raise CorruptFileError(f"PLY file {path} has no 'element vertex' in its header")
    count = _check_count(int(match.group(1)), path=path, what="PLY file")
    # A vertex needs at least 3 bytes in any encoding ("0 0 0" ascii has 6): more than that is a lie.
    if count * 3 > path.stat().st_size:
        raise CorruptFileError(f"PLY file {path} announces {count} vertices but holds only {path.stat().st_size} bytes")
    return count


def _pcd_point_count(path: Path) -> int:
    header = _header_text(path, end=b"\nDATA", what="PCD file")
    match = re.search(r"^POINTS\s+(\d+)\s*$", header, flags=re.MULTILINE)
    if match is None:
        raise CorruptFileError(f"PCD file {path} has no POINTS line in its header")
    count = _check_count(int(match.group(1)), path=path, what="PCD file")
    with open(path, "rb") as handle:
        compressed = b"\nDATA binary_compressed" in handle.read(1 << 16)
    # Uncompressed data needs at least 3 bytes a point; a compressed block is checked by pypcd4.
    if not compressed and count * 3 > path.stat().st_size:
        raise CorruptFileError(f"PCD file {path} announces {count} points but holds only {path.stat().st_size} bytes")
    return count


def _library(name: str, *, purpose: str) -> ModuleType:
    """Import plyfile or pypcd4, or say which extra to install."""
    try:
        return import_extra(name, purpose=purpose)
    except MissingExtraError as exc:
        raise DataError(str(exc)) from None


def _first_field(names: Iterable[str], candidates: Iterable[str]) -> str | None:
    lowered = {name.lower(): name for name in names}
    return next((lowered[c] for c in candidates if c in lowered), None)


def _cloud_from_fields(columns: Mapping[str, Any], *, path: Path, fmt: str) -> PointCloud:
    names = tuple(columns)
    missing = [axis for axis in "xyz" if axis not in names]
    if missing:
        raise CorruptFileError(f"{fmt} file {path} has no {', '.join(missing)} field; it has {', '.join(names)}")
    xyz = np.column_stack([np.asarray(columns[axis], dtype=np.float64) for axis in "xyz"])
    reflectance_name = _first_field(names, REFLECTANCE_FIELDS)
    ring_name = _first_field(names, RING_FIELDS)
    return PointCloud(
        xyz=xyz,
        reflectance=None if reflectance_name is None else np.asarray(columns[reflectance_name]),
        ring=None if ring_name is None else np.asarray(columns[ring_name]),
        source=str(path), metadata={"format": fmt.lower(), "fields": names},
    )


def read_ply(path: StrPath) -> PointCloud:
    """The ``vertex`` element of a PLY file (ascii or binary), read with plyfile.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PointCloud
        The points (N, 3) in metres, with reflectance and ring where the file has them.

    Raises
    ------
    SceneNotFoundError
        When the file does not exist.
    CorruptFileError
        When it cannot be read as announced, or announces more than MAX_POINTS points.
    DataError
        When the reader's package (plyfile, pypcd4) is missing, or the file type is unknown.
    TypeError
        When ``path`` is neither a str nor an os.PathLike.
    """
    plyfile = _library("plyfile", purpose="reading PLY")
    PlyData, PlyParseError = plyfile.PlyData, plyfile.PlyParseError

    path = _existing(path, what="PLY file")
    _ply_vertex_count(path)
    try:
        ply = PlyData.read(str(path))
        vertex = ply["vertex"].data
    except (PlyParseError, KeyError, ValueError, UnicodeDecodeError) as exc:
        raise CorruptFileError(f"PLY file {path} cannot be read ({exc})") from exc
    return _cloud_from_fields({name: vertex[name] for name in vertex.dtype.names}, path=path, fmt="PLY")


def read_pcd(path: StrPath) -> PointCloud:
    """A PCL ``.pcd`` file (ascii, binary or binary_compressed), read with pypcd4.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PointCloud
        The points (N, 3) in metres, with reflectance and ring where the file has them.

    Raises
    ------
    SceneNotFoundError
        When the file does not exist.
    CorruptFileError
        When it cannot be read as announced, or announces more than MAX_POINTS points.
    DataError
        When the reader's package (plyfile, pypcd4) is missing, or the file type is unknown.
    TypeError
        When ``path`` is neither a str nor an os.PathLike.
    """
    PcdCloud = _library("pypcd4", purpose="reading PCD").PointCloud

    path = _existing(path, what="PCD file")
    _pcd_point_count(path)
    try:
        cloud = PcdCloud.from_path(path)
        names = tuple(cloud.fields)
        table = cloud.numpy(names)
    except Exception as exc:  # pypcd4 raises pydantic, struct, lzf and numpy errors alike
        raise CorruptFileError(f"PCD file {path} cannot be read ({exc})") from exc
    table = np.atleast_2d(table)
    return _cloud_from_fields({name: table[:, i] for i, name in enumerate(names)}, path=path, fmt="PCD")


def read_point_cloud(path: StrPath) -> PointCloud:
    """A point cloud by extension: ``.bin`` (KITTI), ``.ply`` or ``.pcd``.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    PointCloud
        The points (N, 3) in metres, with reflectance and ring where the file has them.

    Raises
    ------
    SceneNotFoundError
        When the file does not exist.
    CorruptFileError
        When it cannot be read as announced, or announces more than MAX_POINTS points.
    DataError
        When the reader's package (plyfile, pypcd4) is missing, or the file type is unknown.
    TypeError
        When ``path`` is neither a str nor an os.PathLike.
    """
    path = _existing(path, what="point cloud")
    suffix = path.suffix.lower()
    readers = {".bin": read_kitti_bin, ".ply": read_ply, ".pcd": read_pcd}
    if suffix not in readers:
        raise DataError(f"{path}: unsupported point cloud type {suffix or '(none)'!r}; expected .bin, .ply or .pcd")
    return readers[suffix](path)


# --------------------------------------------------------------------------------------------
# out


def write_ply(path: StrPath, xyz: ArrayLike, *, properties: Mapping[str, ArrayLike] | None = None,
              text: bool = False) -> Path:
    """Write points (N, 3) as a PLY ``vertex`` element (float32 x, y, z) with extra per-point
    ``properties`` (name -> (N,) array, written with its own dtype), using plyfile.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    xyz : array_like
        The points, (N, 3).
    properties : mapping of str to array_like, optional
        Extra per-point columns, each (N,).
    text : bool
        ASCII PLY instead of binary.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        When ``xyz`` or a property has the wrong shape.
    DataError
        When plyfile is not installed.
    """
    plyfile = _library("plyfile", purpose="writing PLY")
    PlyData, PlyElement = plyfile.PlyData, plyfile.PlyElement

    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"xyz must have shape (N, 3); got {xyz.shape}")
    properties = dict(properties or {})
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    columns = [xyz[:, 0], xyz[:, 1], xyz[:, 2]]
    for name, values in properties.items():
        values = np.asarray(values)
        if values.shape != (xyz.shape[0],):
            raise ValueError(f"property {name!r} must have shape ({xyz.shape[0]},); got {values.shape}")
        if values.dtype == bool:
            values = values.astype(np.uint8)
        fields.append((name, values.dtype.newbyteorder("<").str))
        columns.append(values)
    table = np.empty(xyz.shape[0], dtype=fields)
    for (name, _), values in zip(fields, columns):
        table[name] = values
    path = Path(path)
    with written_output(path) as scratch:
        PlyData([PlyElement.describe(table, "vertex")], text=text).write(str(scratch))
    return path


__all__ = ["MAX_POINTS", "PointCloud", "read_kitti_bin", "read_kitti_bin_array", "read_ply", "read_pcd", "read_point_cloud", "write_ply"]
