"""The files of KITTI depth completion, read and written as arrays in metres.

The benchmark's sparse input (``velodyne_raw``) and its semi-dense ground truth (``groundtruth``)
are 16-bit grayscale PNGs: metres = value / 256, value 0 = no data. A method's output is written
in the same format. The colour view (``image``) is an 8-bit RGB PNG of the same size; the
selection sets give the camera's intrinsics (``intrinsics/*.txt``: the 3 x 3 matrix K, nine
numbers row by row), which :func:`read_intrinsics` reads and :func:`intrinsics_geometry` turns
into the way back from depth to points. (A scene of
such a file, normalised to [0, 1], is :func:`sparsescan.data.load_kitti_depth`; the protocol works
in metres throughout.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..files import written_output
from .camera import CameraGeometry
from .errors import CorruptFileError
from .loader_checks import PathLike, _existing_file, read_numbers
from .png_depth import KITTI_DEPTH_DIVISOR, _read_png

#: The largest depth the format holds (metres): 65535 / 256.
MAX_DEPTH_M = float(np.iinfo(np.uint16).max) / KITTI_DEPTH_DIVISOR
#: The largest intrinsics file read (nine numbers take under 200 bytes).
MAX_INTRINSICS_BYTES = 4096


def read_intrinsics(path: PathLike) -> NDArray[np.float64]:
    """The camera matrix K of a depth-completion ``intrinsics/*.txt`` file: nine numbers, row by row.

    Parameters
    ----------
    path
        The text file.

    Returns
    -------
    numpy.ndarray
        float64 (3, 3): ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` (a skew term is kept).

    Raises
    ------
    SceneNotFoundError
        No file at ``path``.
    CorruptFileError
        Not nine finite numbers, a last row other than (0, 0, 1), or a focal length <= 0.
    """
    path = _existing_file(path, what="intrinsics")
    values = read_numbers(path, count=9, max_bytes=MAX_INTRINSICS_BYTES, what="intrinsics (K, row by row)")
    matrix = np.array(values).reshape(3, 3)
    if not np.array_equal(matrix[2], [0.0, 0.0, 1.0]) or matrix[0, 0] <= 0 or matrix[1, 1] <= 0:
        raise CorruptFileError(f"intrinsics {path} is no camera matrix: its last row must be 0 0 1 and its focal "
                               f"lengths > 0; got {matrix.tolist()}")
    return matrix


def intrinsics_geometry(matrix: ArrayLike, shape: tuple[int, int]) -> CameraGeometry:
    """The camera geometry of K alone: points in the camera's own frame (no LiDAR transform known).

    Parameters
    ----------
    matrix : array_like
        K (3, 3), as :func:`read_intrinsics` returns it.
    shape : tuple of int
        The image's (H, W).

    Returns
    -------
    CameraGeometry
        Projection ``[K | 0]`` and the identity as the sensor-to-camera transform.
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    if matrix.shape != (3, 3):
        raise ValueError(f"matrix must be K (3, 3); got shape {matrix.shape}")
    return CameraGeometry(projection=np.column_stack([matrix, np.zeros(3)]), velo_to_rect=np.eye(4),
                          image_shape=(int(shape[0]), int(shape[1])))


def read_depth_png_m(path: PathLike, *, what: str = "KITTI depth") -> NDArray[np.float64]:
    """A KITTI depth-completion PNG as depth in metres, NaN where it holds no data.

    Parameters
    ----------
    path
        The 16-bit grayscale PNG (``velodyne_raw`` or ``groundtruth`` or a method's output).
    what
        What the file is, for messages.

    Returns
    -------
    numpy.ndarray
        float64 (H, W): value / 256 where value > 0, NaN where value = 0.

    Raises
    ------
    SceneNotFoundError
        No file at ``path``.
    CorruptFileError
        The file is no PNG, not 16-bit grayscale, or over the size limits.
    """
    path = _existing_file(path, what=what)
    raw = _read_png(path, what=what)
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise CorruptFileError(f"{what} {path} must be a 16-bit grayscale PNG (uint16, 2-D); "
                               f"got dtype {raw.dtype}, shape {raw.shape}")
    depth = raw.astype(np.float64) / KITTI_DEPTH_DIVISOR
    depth[raw == 0] = np.nan
    return depth


def read_color_png(path: PathLike, *, shape: tuple[int, int] | None = None) -> NDArray[np.uint8]:
    """The colour view (8-bit RGB; an alpha channel is dropped), of ``shape`` when given.

    Parameters
    ----------
    path
        The PNG.
    shape
        The (H, W) it must have (the depth map's), or None.

    Returns
    -------
    numpy.ndarray
        uint8 (H, W, 3).

    Raises
    ------
    CorruptFileError
        Not an 8-bit RGB(A) PNG, or not of ``shape``.
    """
    path = _existing_file(path, what="colour image")
    color = _read_png(path, what="colour image")
    if color.ndim != 3 or color.shape[2] not in (3, 4) or color.dtype != np.uint8:
        raise CorruptFileError(f"colour image {path} must be 8-bit RGB; got {color.dtype} {color.shape}")
    if shape is not None and color.shape[:2] != tuple(shape):
        raise CorruptFileError(f"colour image {path} is {color.shape[1]}x{color.shape[0]}; the depth map is "
                               f"{shape[1]}x{shape[0]}")
    return np.ascontiguousarray(color[:, :, :3])


def encode_depth_png(depth_m: ArrayLike) -> NDArray[np.uint16]:
    """Depth in metres as the format's uint16 values: round(256 d), 0 where d is NaN.

    A finite depth that would round to 0 (below 1/512 m) is stored as 1 (1/256 m), so that no
    measured pixel reads back as "no data".

    Parameters
    ----------
    depth_m : array_like
        (H, W) depth in metres; NaN = no data.

    Returns
    -------
    numpy.ndarray
        uint16 (H, W).

    Raises
    ------
    ValueError
        When ``depth_m`` is not 2-D, holds inf, a negative depth, or a depth over
        :data:`MAX_DEPTH_M`.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.ndim != 2 or depth.size == 0:
        raise ValueError(f"depth_m must be a non-empty 2-D array (H, W); got shape {depth.shape}")
    known = ~np.isnan(depth)
    values = depth[known]
    if not np.all(np.isfinite(values)) or (values < 0).any() or (values > MAX_DEPTH_M).any():
        raise ValueError(f"depth_m must be NaN (no data) or finite metres in [0, {MAX_DEPTH_M:.4f}] "
                         f"(the format's range); got [{values.min():g}, {values.max():g}]")
    encoded = np.zeros(depth.shape, dtype=np.uint16)
    encoded[known] = np.maximum(np.rint(values * KITTI_DEPTH_DIVISOR), 1).astype(np.uint16)
    return encoded


def write_depth_png(path: PathLike, depth_m: ArrayLike) -> Path:
    """Write ``depth_m`` (metres, NaN = no data) as a KITTI depth PNG (:func:`encode_depth_png`).

    Parameters
    ----------
    path
        The file to write (``.png``).
    depth_m : array_like
        (H, W) depth in metres.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    ValueError
        As :func:`encode_depth_png`, or a path that does not end in ``.png``.
    OSError
        When the file cannot be written.
    """
    import imageio.v3 as iio

    target = Path(path)
    if target.suffix.lower() != ".png":
        raise ValueError(f"path must end in .png (the KITTI depth format); got {str(path)!r}")
    with written_output(target) as scratch:  # never through a link, a pipe or a device (sparsescan.files)
        iio.imwrite(scratch, encode_depth_png(depth_m), extension=".png")
    return target


__all__ = ["MAX_DEPTH_M", "MAX_INTRINSICS_BYTES", "encode_depth_png", "intrinsics_geometry", "read_color_png",
           "read_depth_png_m", "read_intrinsics", "write_depth_png"]
