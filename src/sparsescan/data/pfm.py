"""PFM (Portable Float Map) files: reading, writing, and loading a disparity PFM as a scene.

PFM has no well-kept reader that handles both byte orders and the scale field in the numpy stack,
so :func:`read_pfm` / :func:`write_pfm` are written here by hand, following the netpbm description
(http://netpbm.sourceforge.net/doc/pfm.html) that Middlebury's own instructions cite.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..scene import Scene
from .errors import CorruptFileError, DataError
from ..files import write_output_bytes
from .loader_checks import PathLike, _check_file_bytes, _check_sizes, _existing_file, check_unknown_policy
from .normalised_scene import _default_name, _scene_from_normalised


@dataclass(frozen=True)
class PfmImage:
    """A decoded PFM file: rows top to bottom, float32, (H, W) or (H, W, 3)."""

    data: np.ndarray
    scale: float
    little_endian: bool


_PFM_HEADER = re.compile(rb"(P[Ff])\s+(\d+)\s+(\d+)\s+([-+0-9.eE]+)\s")


def read_pfm(path: PathLike) -> PfmImage:
    """Read a Portable Float Map (hand-written: see the module docstring).

    The header is ``PF`` (colour) or ``Pf`` (grey), width, height, and a scale whose sign gives the
    byte order (negative: little-endian). Rows are stored bottom to top; they are returned top to
    bottom.

    Parameters
    ----------
    path
        The ``.pfm`` file.

    Returns
    -------
    PfmImage
        The float32 data (H, W) or (H, W, 3), top row first, and the header's scale.

    Raises
    ------
    SceneNotFoundError
        No file at ``path``.
    CorruptFileError
        A malformed header, a size over the limits, or fewer bytes than the header declares.
    """
    path = _existing_file(path, what="PFM file")
    _check_file_bytes(path, what="PFM file")
    raw = path.read_bytes()
    match = _PFM_HEADER.match(raw[:256])
    if match is None:
        raise CorruptFileError(f"PFM file {path} has no valid header (expected 'Pf' or 'PF', width, height, scale)")
    kind, width, height, scale_text = match.groups()
    width, height = int(width), int(height)
    try:
        scale = float(scale_text)
    except ValueError:
        raise CorruptFileError(f"PFM file {path} has an unreadable scale {scale_text!r}") from None
    if width < 1 or height < 1 or scale == 0.0 or not np.isfinite(scale):
        raise CorruptFileError(
            f"PFM file {path} has an invalid header: width={width}, height={height}, scale={scale_text.decode()}"
        )
    _check_sizes(path, height, width, what="PFM file")
    channels = 3 if kind == b"PF" else 1
    little_endian = scale < 0
    expected = width * height * channels * 4
    payload = raw[match.end():]
    if len(payload) != expected:
        raise CorruptFileError(
            f"PFM file {path} holds {len(payload)} data bytes; a {width}x{height}x{channels} float map needs {expected}"
        )
    data = np.frombuffer(payload, dtype="<f4" if little_endian else ">f4")
    shape = (height, width) if channels == 1 else (height, width, 3)
    data = np.flipud(data.reshape(shape)).astype(np.float32)
    return PfmImage(data=data, scale=abs(scale), little_endian=little_endian)


def write_pfm(path: PathLike, data: npt.ArrayLike, *, scale: float = 1.0, little_endian: bool = True) -> Path:
    """Write a grey (H, W) or colour (H, W, 3) Portable Float Map (hand-written, see above).

    Parameters
    ----------
    path
        The file to write.
    data
        The image, stored as float32, top row first.
    scale
        The header's scale magnitude (> 0).
    little_endian
        The byte order (the sign of the stored scale).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    TypeError
        ``data`` does not hold real numbers.
    ValueError
        ``data`` is empty or not (H, W) or (H, W, 3), or ``scale`` is not a finite number > 0.
    """
    array = np.asarray(data)
    if not np.issubdtype(array.dtype, np.floating) and not np.issubdtype(array.dtype, np.integer):
        raise TypeError(f"data must hold real numbers; got dtype {array.dtype}")
    if not (array.ndim == 2 or (array.ndim == 3 and array.shape[2] == 3)):
        raise ValueError(f"data must have shape (H, W) or (H, W, 3); got {array.shape}")
    if array.shape[0] < 1 or array.shape[1] < 1:
        raise ValueError(f"data must not be empty; got shape {array.shape}")
    if isinstance(scale, bool) or not isinstance(scale, numbers.Real) or not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a finite real number > 0 (the byte order sets its sign); got {scale!r}")
    kind = "PF" if array.ndim == 3 else "Pf"
    signed_scale = -float(scale) if little_endian else float(scale)
    header = f"{kind}\n{array.shape[1]} {array.shape[0]}\n{signed_scale:g}\n".encode("ascii")
    body = np.flipud(array).astype("<f4" if little_endian else ">f4").tobytes()
    path = Path(path)
    write_output_bytes(path, header + body, what="PFM file")
    return path


def load_pfm(path: PathLike, *, unknown: str = "mask", crop: Sequence[int] | None = None,
             name: str | None = None) -> Scene:
    """Load a disparity PFM such as Middlebury 2014's ``disp0.pfm`` (+inf = unknown).

    ``x = d / max(finite d)`` and ``unit_scale = max(finite d)`` (unit ``"disparity_px"``). The
    header's scale magnitude is kept in ``metadata["pfm_scale"]`` but not applied, as Middlebury
    writes 1 there. NaN and negative values are refused as corrupt.

    Parameters
    ----------
    path
        The PFM file.
    unknown
        ``"mask"`` (unknown pixels are NaN, left out of scores) or ``"zero"`` (kept as depth 0).
    crop
        ``(row0, col0, height, width)`` to keep only a window, or None.
    name
        Scene name; defaults to ``<parent folder>/<file stem>``.

    Returns
    -------
    Scene
        The normalised depth with its unit conversion and metadata.

    Raises
    ------
    SceneNotFoundError
        No file at ``path``.
    CorruptFileError
        The file is damaged, not of this format, or declares a size over the limits of
        :mod:`sparsescan.limits`.
    ValueError
        ``unknown`` or ``crop`` not as above.
    """
    check_unknown_policy(unknown)
    image = read_pfm(path)
    path = Path(path)
    if image.data.ndim != 2:
        raise CorruptFileError(f"PFM file {path} is a 3-channel (PF) map; a disparity map must be grey (Pf)")
    disparity = image.data.astype(np.float64)
    if np.isnan(disparity).any():
        raise CorruptFileError(f"PFM file {path} contains NaN; only inf may mark unknown disparity")
    if (disparity < 0).any():  # -inf included: only +inf marks unknown in Middlebury's convention
        raise CorruptFileError(f"PFM file {path} contains negative disparity (min {disparity.min():g})")
    known = np.isfinite(disparity)
    if not known.any():
        raise DataError(f"{path}: no valid pixel; every disparity is inf (unknown)")
    peak = float(disparity[known].max())
    if peak <= 0.0:
        raise DataError(f"{path}: every finite disparity is 0, so there is no range to normalise by")
    return _scene_from_normalised(
        np.where(known, disparity, 0.0) / peak,
        known,
        path=path,
        name=name or _default_name(path),
        unit="disparity_px",
        unit_scale=peak,
        unknown=unknown,
        crop=crop,
        metadata={
            "format": "pfm",
            "encoding": "x = d / max finite d; inf = unknown",
            "pfm_scale": image.scale,
            "pfm_little_endian": image.little_endian,
        },
    )
