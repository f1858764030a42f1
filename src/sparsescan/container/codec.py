"""The ``.ssf`` codec (the documentation's "frame container" page): samples quantised to n bits
and stored in the canonical order a decoder regenerates from the pattern code, exactly
G(xi, n, S) payload bits.

This module packs and unpacks the bytes; the pieces it builds on are :mod:`.quantization` (the
n-bit codes), :mod:`.positions` (the canonical positions, rebuilt through the sampler's registry
entry) and :mod:`.frame` (the decoded frame).
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
import zlib

import numpy as np

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from .._validate import short_repr
from ..acquisition import Acquisition
from .frame import Frame
from .header import (_FIXED, CRC_BYTES, FLAG_NO_ECHO, HEADER_BYTES, MAGIC, MAX_METADATA_BYTES, MAX_PIXELS,
                     MAX_SAMPLES, PATTERN_CODES, VERSION, FrameFormatError, _as_bytes, _parse_metadata,
                     check_frame_bits, check_header, read_header)
from .positions import _canonical, _decode_positions
from .quantization import dequantize, quantize

if TYPE_CHECKING:
    from ..sampling.previous import PreviousFrame


def _jsonable(value, where: str):
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or isinstance(value, (bool, str, int)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{where} is not finite ({value!r}); the frame header stores only finite numbers")
        return value
    if isinstance(value, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        return {str(k): _jsonable(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise ValueError(f"{where} ({type(value).__name__}) cannot be stored in the frame header")


def pack_frame(acquisition: Acquisition, *, bits: int = 8) -> bytes:
    """Encode ``acquisition`` as one frame with samples quantised to ``bits`` (1-16) bits.

    Parameters
    ----------
    acquisition
        The samples of one frame; a sampler the registry can rebuild positions for, or an
        irregular pattern (stored as its N-bit map).
    bits
        Bits per stored sample n, 1..16.

    Returns
    -------
    bytes
        The frame: header, metadata, exactly G(xi, n, S) payload bits in whole bytes, CRC-32.

    Raises
    ------
    TypeError
        ``acquisition`` is not an :class:`~sparsescan.acquisition.Acquisition`.
    ValueError
        An image or sample count over the limits, depths outside [0, 1], or a pattern the
        acquisition does not carry.
    """
    if not isinstance(acquisition, Acquisition):
        raise TypeError(f"acquisition must be a sparsescan Acquisition; got {type(acquisition).__name__}")
    bits = check_frame_bits(bits)
    height, width = acquisition.shape
    if height < 1 or width < 1 or height * width > MAX_PIXELS:
        raise ValueError(f"the frame must have 1 to {MAX_PIXELS} pixels; got {height}x{width}")
    if acquisition.samples > MAX_SAMPLES:
        raise ValueError(f"a frame holds at most {MAX_SAMPLES} samples (sparsescan.limits); the acquisition has "
                         f"{acquisition.samples}: lower the ratio or split the frame")
    try:
        indices, pattern, pilot = _canonical(acquisition)
    except FrameFormatError as exc:
        raise ValueError(f"the acquisition's parameters do not describe its pattern: {exc}") from None
    if indices.size != acquisition.samples or not np.array_equal(np.sort(indices), np.sort(acquisition.indices)):
        raise ValueError(
            f"the acquisition's {acquisition.samples} positions are not the {indices.size} that its "
            f"pattern ({acquisition.pattern_kind!r}) and params regenerate; it cannot be stored this way")
    sorter = np.argsort(acquisition.indices, kind="stable")
    values = acquisition.values[sorter[np.searchsorted(acquisition.indices, indices, sorter=sorter)]]
    no_echo = bool(np.isnan(values).any())
    codes = quantize(values, bits=bits, no_echo=no_echo)

    metadata = {"sampler": str(acquisition.sampler), "ratio_target": float(acquisition.ratio_target),
                "params": _jsonable(dict(acquisition.params), "params")}
    text = json.dumps(metadata, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")
    if len(text) > MAX_METADATA_BYTES:
        raise ValueError(f"the sampler name and params take {len(text)} bytes of JSON; at most "
                         f"{MAX_METADATA_BYTES} fit in a frame header")

    pattern_bits = 0 if pattern is None else int(pattern.size)
    shifts = np.arange(bits - 1, -1, -1, dtype=np.uint16)
    sample_bits = ((codes[:, None] >> shifts[None, :]) & 1).astype(np.uint8).ravel()
    stream = sample_bits if pattern is None else np.concatenate([pattern.astype(np.uint8), sample_bits])
    payload = np.packbits(stream).tobytes()
    header = MAGIC + _FIXED.pack(VERSION, FLAG_NO_ECHO if no_echo else 0, height, width, bits,
                                 PATTERN_CODES[acquisition.pattern_kind], len(text), int(codes.size),
                                 pattern_bits)
    body = header + text + payload
    return body + struct.pack(">I", zlib.crc32(body))



def unpack_frame(data: bytes | bytearray | memoryview, *, previous: PreviousFrame | None = None,
                 pose: ArrayLike | None = None, timestamp: float | None = None) -> Frame:
    """Decode one frame.

    Parameters
    ----------
    data
        The bytes of one whole frame.
    previous, pose, timestamp
        What a receiver holds for a temporal plan's frame (pattern "predicted"): its previous
        decoded frame (its reconstruction, samples, layout, pose and time) and the current
        frame's pose and time; the plan is rebuilt from them. Other frames need none of them.

    Returns
    -------
    Frame
        The header's fields, the sample positions rebuilt from the pattern code, the values.

    Raises
    ------
    FrameFormatError
        Any defect (magic, version, sizes over the limits, CRC, metadata, pattern), named.
    TypeError
        ``data`` is not bytes, bytearray or memoryview.
    """
    view = _as_bytes(data)
    header = read_header(view)
    if header.version != VERSION:
        raise FrameFormatError(f"unsupported frame version {header.version}; this reader knows version {VERSION}")
    stored_crc = struct.unpack_from(">I", view, len(view) - CRC_BYTES)[0]
    computed_crc = zlib.crc32(view[:len(view) - CRC_BYTES])
    if stored_crc != computed_crc:
        hint = ""
        if header.frame_bytes != len(view):
            hint = (f"; its header implies {header.frame_bytes} bytes but it has {len(view)} "
                    f"({'truncated' if header.frame_bytes > len(view) else 'trailing data'}?)")
        raise FrameFormatError(f"CRC-32 mismatch (stored {stored_crc:08x}, computed "
                               f"{computed_crc:08x}): the frame is corrupt{hint}")
    kind = check_header(header, len(view))
    height, width = header.height, header.width

    start = HEADER_BYTES
    metadata = _parse_metadata(bytes(view[start:start + header.metadata_bytes]))
    params = metadata["params"]
    _check_params(metadata["sampler"], params)
    start += header.metadata_bytes
    payload = np.frombuffer(view[start:start + header.payload_bytes], dtype=np.uint8)
    used = header.pattern_bits + header.sample_count * header.bits
    if used % 8 and payload[-1] & ((1 << (8 - used % 8)) - 1):
        raise FrameFormatError("the payload's padding bits are not zero")
    pattern = None
    if kind != "none" and header.pattern_bits:
        pattern = np.unpackbits(payload[:(header.pattern_bits + 7) // 8], count=header.pattern_bits).view(bool)

    try:
        indices, pilot = _decode_positions(kind, (height, width), metadata["sampler"], params, pattern, header,
                                           {"previous": previous, "pose": pose, "timestamp": timestamp})
    except FrameFormatError:
        raise
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise FrameFormatError(f"the header's params do not describe a valid pattern: {exc}") from None

    codes = _unpack_codes(payload, header.pattern_bits, header.sample_count, header.bits)
    no_echo = bool(header.flags & FLAG_NO_ECHO)
    values = dequantize(codes, bits=header.bits, no_echo=no_echo)
    for array in (indices, codes, values):
        array.setflags(write=False)
    if pattern is not None:
        pattern.setflags(write=False)
    return Frame(shape=(height, width), bits=header.bits, sampler=metadata["sampler"],
                 ratio_target=metadata["ratio_target"], params=params, pattern_kind=kind,
                 pattern_code=pattern, indices=indices, codes=codes, values=values,
                 no_echo_reserved=no_echo, pilot_count=pilot)


def _check_params(sampler: str, params: dict) -> None:
    """Each of the header's params that is a field of the sampler's options record, checked by
    that field's rule (a draw or solver it knows, k in its choices, ...), and a ``seed`` in
    [0, 2**64) as the kernel's SplitMix64 takes it; a sampler the registry does not know is left
    to the pattern's layout."""
    from ..options import check_field
    from ..sampling.registry import SAMPLERS

    seed = params.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**64):
        raise FrameFormatError(f"the header's seed must be an integer in [0, 2**64); got {short_repr(seed)}")
    entry = SAMPLERS.get(sampler)
    if entry is None:
        return
    for item in dataclasses.fields(entry.options):
        if item.name in params:
            try:
                check_field(f"the header's params[{item.name!r}]", params[item.name], item.metadata)
            except (ValueError, TypeError) as exc:
                raise FrameFormatError(str(exc)) from None


def _unpack_codes(payload: np.ndarray, offset: int, count: int, bits: int) -> np.ndarray:
    """``count`` codes of ``bits`` (1-16) bits each, MSB first, starting at bit ``offset`` of
    ``payload``: linear in the codes, 2 bytes a code plus a copy of their bytes.

    Eight consecutive codes fill exactly ``bits`` bytes, so once the codes' bytes are realigned to
    start on a byte they are read as a (groups, bits) byte table: code j of a group sits at the
    same byte and bit position of every row, one vector operation per j.
    """
    codes = np.zeros(count, dtype=np.uint16)
    if count == 0:
        return codes
    first, shift = divmod(offset, 8)
    length = (count * bits + 7) // 8
    groups = -(-count // 8)
    table = np.zeros((groups, bits + 2), dtype=np.uint8)  # two spare bytes: a code spans up to 3
    filled = np.zeros(groups * bits, dtype=np.uint8)
    if shift:  # byte i of the codes: the low 8 - shift bits of one payload byte, the high ones of the next
        raw = payload[first:first + length + 1]
        filled[:length] = raw[:length] << np.uint8(shift)
        filled[:raw.size - 1] |= raw[1:length + 1] >> np.uint8(8 - shift)
    else:
        filled[:length] = payload[first:first + length]
    table[:, :bits] = filled.reshape(groups, bits)
    del filled
    mask = np.uint32((1 << bits) - 1)
    for j in range(8):
        byte, within = divmod(j * bits, 8)
        window = table[:, byte].astype(np.uint32) << 16
        window |= table[:, byte + 1].astype(np.uint32) << 8
        window |= table[:, byte + 2]
        window >>= 24 - within - bits
        window &= mask
        target = codes[j::8]
        target[:] = window[:target.size]
    return codes
