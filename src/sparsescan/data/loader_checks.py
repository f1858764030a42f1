"""Checks shared by the depth-file loaders: the unknown-pixel policy, the crop window, and a file's
existence and sizes against :mod:`sparsescan.limits` before its pixels are read."""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from pathlib import Path

from ..files import FileRefusedError, check_input, read_input
from ..limits import MAX_DEPTH_FILE_BYTES, check_file_bytes, check_image_size, check_memory
from ..scene import UNKNOWN_POLICIES
from .errors import CorruptFileError, DataError, SceneNotFoundError

PathLike = str | os.PathLike


def check_unknown_policy(unknown: object) -> str:
    """The unknown-pixel policy: "mask" or "zero".

    Parameters
    ----------
    unknown
        The value to check.

    Returns
    -------
    str
        ``unknown``.

    Raises
    ------
    ValueError
        Any other value.
    """
    if unknown not in UNKNOWN_POLICIES:
        raise ValueError(f"unknown must be one of {', '.join(map(repr, UNKNOWN_POLICIES))}; got {unknown!r}")
    return unknown


def check_crop(crop: Sequence[int] | None, shape: tuple[int, int]) -> tuple[int, int, int, int] | None:
    """``crop = (row0, col0, height, width)`` inside an image of ``shape``, or None.

    Parameters
    ----------
    crop
        The window, or None for the whole image.
    shape
        The image's (H, W).

    Returns
    -------
    tuple of int or None
        ``(row0, col0, height, width)`` as ints, or None.

    Raises
    ------
    TypeError
        A window of four values that are not all integers.
    ValueError
        Not four values, or a window that does not lie inside the image.
    """
    if crop is None:
        return None
    if isinstance(crop, (str, bytes)) or not hasattr(crop, "__len__") or len(crop) != 4:
        raise ValueError(f"crop must be a tuple (row0, col0, height, width); got {crop!r}")
    if not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in crop):
        raise TypeError(f"crop must hold four integers (row0, col0, height, width); got {crop!r}")
    row0, col0, height, width = (int(v) for v in crop)
    rows, cols = shape
    if row0 < 0 or col0 < 0 or height < 1 or width < 1 or row0 + height > rows or col0 + width > cols:
        raise ValueError(
            f"crop (row0, col0, height, width) must satisfy 0 <= row0, row0 + height <= {rows}, "
            f"0 <= col0, col0 + width <= {cols}, height >= 1, width >= 1; got {crop!r}"
        )
    return row0, col0, height, width


def _existing_file(path: PathLike, *, what: str, max_bytes: int | None = None) -> Path:
    """``path`` when :func:`sparsescan.files.check_input` accepts it: a regular file once links
    are followed (pipes, devices, folders, sockets and link loops refused), of a name the system
    takes and at most ``max_bytes`` bytes."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike; got {type(path).__name__}")
    try:
        return check_input(path, what=what, max_bytes=max_bytes)
    except FileRefusedError as exc:
        error = {"missing": SceneNotFoundError, "size": CorruptFileError}.get(exc.reason, DataError)
        raise error(str(exc)) from None


def _check_sizes(path: Path, height, width, *, what: str) -> None:
    """The limits of :mod:`sparsescan.limits` on a file's declared size, before its pixels are read."""
    try:
        height, width = check_image_size(height, width, what=f"{what} {path}")
    except (ValueError, TypeError) as exc:
        raise CorruptFileError(str(exc)) from None
    check_memory(height, width, stage="scene", what=f"the scene of {what} {path}")


def _check_file_bytes(path: Path, *, what: str) -> None:
    try:
        check_file_bytes(path.stat().st_size, MAX_DEPTH_FILE_BYTES, what=f"{what} {path}")
    except ValueError as exc:
        raise CorruptFileError(str(exc)) from None



def read_numbers(path: Path, *, count: int, max_bytes: int, what: str) -> list[float]:
    """The ``count`` finite numbers of a small text file (whitespace-separated), its size checked
    before it is read.

    Parameters
    ----------
    path : pathlib.Path
        An existing file.
    count : int
        How many numbers it must hold.
    max_bytes : int
        The largest file read.
    what : str
        What the file is, for messages.

    Returns
    -------
    list of float
        The numbers, in file order.

    Raises
    ------
    FileRefusedError
        No regular file (a pipe, a device, a folder, a link loop), or larger than ``max_bytes``.
    CorruptFileError
        Not ASCII numbers, or not ``count`` finite ones.
    """
    data = read_input(path, what=what, max_bytes=max_bytes)  # a regular file of at most max_bytes
    try:
        values = [float(v) for v in data.decode("ascii").split()]
    except (UnicodeDecodeError, ValueError):
        raise CorruptFileError(f"{what} {path} must be {count} numbers") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise CorruptFileError(f"{what} {path} must hold {count} finite numbers; got {len(values)}")
    return values
