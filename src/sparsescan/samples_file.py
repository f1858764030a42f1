"""Samples files: an acquisition's samples as an ``.npz`` archive (the layout ``sparsescan unpack -o``
writes and ``sparsescan reconstruct`` reads).

- ``shape``: int array ``[H, W]``;
- ``indices``: 1-D integer array of flat indices ``row * W + col``, each in ``[0, H*W)``, no repeats;
- ``values``: 1-D float array of the same length, normalised depth in [0, 1], NaN for a no-return.

Other arrays (``rows``, ``cols``, ``codes``, ``sampler``, ...) may be present and are ignored,
except ``sampler``, which is reported.

The reader trusts nothing: the file's size, each member's ``.npy`` header (dtype
and shape) and the declared image size are checked against :mod:`sparsescan.limits` before any
array is read, pickled (object) members are refused unread, and every failure, a damaged zip
included, is a :class:`SamplesFileError` (a ``ValueError``) of one line.
"""

from __future__ import annotations

import os
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .acquisition import Acquisition
from .files import FileRefusedError, open_input
from .limits import MAX_SAMPLES_FILE_BYTES, check_image_size

REQUIRED_SAMPLE_KEYS = ("shape", "indices", "values")
#: The longest sampler name read from a samples file (longer ones are reported as "external").
_MAX_SAMPLER_CHARS = 256
#: What a damaged zip or .npy member can raise while it is read (zlib, zipfile, numpy.lib.format,
#: whose header parser tokenizes the header text).
_DAMAGE = (OSError, EOFError, ValueError, KeyError, IndexError, struct.error, zlib.error, zipfile.BadZipFile,
           NotImplementedError, RuntimeError, OverflowError, UnicodeDecodeError, SyntaxError, tokenize.TokenError)


class SamplesFileError(ValueError):
    """The file is not a valid samples ``.npz`` (damaged, foreign, hostile or too large)."""


def read_samples(path: str | os.PathLike[str]) -> Acquisition:
    """The Acquisition of the samples file at ``path`` (the layout in the module docstring).

    Parameters
    ----------
    path
        A samples ``.npz``, such as ``sparsescan unpack -o`` writes.

    Returns
    -------
    Acquisition
        Its positions and values, the image shape and the sampler named in it.

    Raises
    ------
    SamplesFileError
        The file cannot be read, is too large, is damaged or foreign, holds pickled members, or
        declares sizes over the limits; one line naming the file and what is wrong.
    """
    try:
        stream = open_input(path, what="samples file", max_bytes=MAX_SAMPLES_FILE_BYTES)
    except FileRefusedError as exc:
        raise SamplesFileError(str(exc)) from None
    path = Path(path)
    with stream:
        try:
            archive = zipfile.ZipFile(stream)
        except _DAMAGE as exc:
            raise SamplesFileError(f"{path}: not a readable .npz archive ({_reason(exc)}); a samples file is "
                                   "the .npz `sparsescan unpack -o` writes") from None
        with archive:
            return _read_archive(path, archive)


def _read_archive(path: Path, archive: zipfile.ZipFile) -> Acquisition:
    """The Acquisition of an open samples archive (see :func:`read_samples`)."""
    names = archive.namelist()
    repeated = sorted({name for name in names if names.count(name) > 1}) if len(set(names)) < len(names) else []
    if repeated:
        # zipfile reads the last of two members of one name, numpy the first: refuse the ambiguity.
        raise SamplesFileError(f"{path}: the archive holds {len(repeated)} member name(s) twice "
                               f"({', '.join(map(repr, repeated[:3]))}); a samples file holds each array once")
    members = {name[:-4]: name for name in names if name.endswith(".npy")}
    missing = [key for key in REQUIRED_SAMPLE_KEYS if key not in members]
    if missing:
        raise SamplesFileError(f"{path}: missing array(s) {', '.join(missing)}; a samples file holds "
                               f"{', '.join(REQUIRED_SAMPLE_KEYS)} (as written by `sparsescan unpack -o`)")
    reader = _MemberReader(path, archive, members)
    shape = reader.read("shape", kinds="iu", max_items=16, describe="two positive integers [H, W]")
    if shape.shape != (2,) or np.any(shape < 1):
        raise SamplesFileError(f"{path}: 'shape' must be two positive integers [H, W]; "
                               f"got {_preview(shape)} of dtype {shape.dtype}")
    try:
        height, width = check_image_size(int(shape[0]), int(shape[1]), what="the samples' image")
    except ValueError as exc:
        raise SamplesFileError(f"{path}: {exc}") from None
    pixels = height * width
    indices = reader.read("indices", kinds="iu", max_items=pixels, ndim=1, describe="a 1-D integer array",
                          why=f"one per pixel of {height}x{width} at most")
    values = reader.read("values", kinds="f", max_items=indices.size, ndim=1,
                         describe=f"a float array of the indices' length {indices.size}",
                         why=f"one per index ({indices.size})")
    sampler = reader.sampler()
    if values.shape != indices.shape:
        raise SamplesFileError(f"{path}: 'values' must be a float array of the indices' length "
                               f"{indices.size}; got shape {values.shape}")
    if indices.size == 0:
        raise SamplesFileError(f"{path}: no samples")
    low, high = int(indices.min()), int(indices.max())
    if low < 0 or high >= pixels:
        raise SamplesFileError(f"{path}: indices must lie in [0, {pixels}) for shape {height}x{width}; "
                               f"got range [{low}, {high}]")
    if np.unique(indices).size != indices.size:
        raise SamplesFileError(f"{path}: 'indices' repeats a pixel")
    values = values.astype(np.float64, copy=False)
    known = values[~np.isnan(values)]
    outside = int(np.count_nonzero((known < 0.0) | (known > 1.0)))  # inf counts as outside
    if outside:
        raise SamplesFileError(
            f"{path}: {outside} of {values.size} sample values lie outside the depth range [0, 1] "
            f"(min {known.min():.6g}, max {known.max():.6g}); values are normalised depth, NaN for a no-return")
    return Acquisition(shape=(height, width), indices=indices.astype(np.int64, copy=False), values=values,
                       stages=(), sampler=sampler, ratio_target=indices.size / pixels)


class _MemberReader:
    """Reads one ``.npy`` member of the archive after checking its header."""

    def __init__(self, path: Path, archive: zipfile.ZipFile, members: dict[str, str]):
        self.path, self.archive, self.members = path, archive, members

    def read(self, key: str, *, kinds: str, max_items: int, ndim: int | None = None, describe: str = "",
             why: str = "") -> np.ndarray:
        where = f"{self.path}: array {key!r}"
        try:
            with self.archive.open(self.members[key]) as handle:
                shape, dtype = self._header(handle, where)
                if dtype.hasobject:
                    raise SamplesFileError(f"{where} holds Python objects (a pickle), which are never read")
                if dtype.kind not in kinds or (ndim is not None and len(shape) != ndim):
                    raise SamplesFileError(f"{self.path}: {key!r} must be {describe or 'a ' + kinds + ' array'}; "
                                           f"got dtype {dtype}, shape {_shape_text(shape)}")
                items = 1
                for length in shape:
                    items *= length
                if items > max_items:
                    raise SamplesFileError(f"{where} declares {items} items; at most {max_items} are accepted"
                                           + (f" ({why})" if why else ""))
                handle.seek(0)  # read_array reads the header again itself
                array = np.lib.format.read_array(handle, allow_pickle=False)
        except SamplesFileError:
            raise
        except _DAMAGE as exc:
            raise SamplesFileError(f"{where} is damaged ({_reason(exc)})") from None
        return array

    @staticmethod
    def _header(handle, where: str):
        version = np.lib.format.read_magic(handle)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
        else:
            raise SamplesFileError(f"{where} has an unknown .npy version {version}")
        return shape, dtype

    def sampler(self) -> str:
        if "sampler" not in self.members:
            return "external"
        try:
            name = self.read("sampler", kinds="U", max_items=1)
        except SamplesFileError:
            return "external"
        text = str(name)
        return text if 0 < len(text) <= _MAX_SAMPLER_CHARS and name.ndim == 0 else "external"


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _shape_text(shape) -> str:
    text = str(tuple(shape))
    return text if len(text) <= 80 else text[:77] + "..."


def _preview(array: np.ndarray) -> str:
    # Only the first few entries: a hostile (61992, 0) 'shape' would otherwise become a list of
    # 61992 lists in the message, memory that the file's size does not bound.
    flat = array.reshape(-1)[:8]
    text = str(flat.tolist()) if array.ndim == 1 and array.size <= 8 else f"{flat.tolist()}... of shape {array.shape}"
    return text if len(text) <= 80 else text[:77] + "..."


__all__ = ["REQUIRED_SAMPLE_KEYS", "SamplesFileError", "read_samples"]
