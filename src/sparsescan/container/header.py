"""The frame header of the ``.ssf`` format (the documentation's "frame container" page): its fixed fields, the metadata
JSON, and the checks that every size agrees with the bytes present before anything is allocated."""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass

from .._validate import check_int_range
from ..limits import MAX_FRAME_SAMPLES, MAX_IMAGE_PIXELS

MAGIC = b"\x89SSF\r\n\x1a\n"
VERSION = 1
#: Header layout after the magic, big-endian: version, flags, H, W, n, pattern kind, metadata
#: length, sample count M, pattern bits P.
_FIXED = struct.Struct(">HHIIBBHII")
HEADER_BYTES = len(MAGIC) + _FIXED.size
CRC_BYTES = 4
#: Flag bit 0: the all-ones code of n bits means "no echo" (NaN), not a depth.
FLAG_NO_ECHO = 0x0001
_KNOWN_FLAGS = FLAG_NO_ECHO
#: The largest image a frame may describe (H x W) and the most samples it may hold
#: (sparsescan.limits); larger headers are refused before allocating.
MAX_PIXELS = MAX_IMAGE_PIXELS
MAX_SAMPLES = MAX_FRAME_SAMPLES
#: The longest metadata (UTF-8 JSON) a header may carry.
MAX_METADATA_BYTES = 4096
MIN_BITS, MAX_BITS = 1, 16
PATTERN_CODES = {"none": 0, "representatives": 1, "full": 2, "predicted": 3}
_PATTERN_NAMES = {code: name for name, code in PATTERN_CODES.items()}
#: The largest well-formed frame: metadata at its cap, a full N-bit map and MAX_SAMPLES samples of 16 bits.
MAX_FRAME_BYTES = HEADER_BYTES + MAX_METADATA_BYTES + (MAX_PIXELS + MAX_SAMPLES * MAX_BITS + 7) // 8 + CRC_BYTES


class FrameFormatError(ValueError):
    """The bytes are not a valid sparsescan frame (corrupt, truncated or hostile)."""


def check_frame_bits(bits: object) -> int:
    """Bits per stored sample n: an integer in [1, 16].

    Parameters
    ----------
    bits
        The value to check.

    Returns
    -------
    int
        ``bits``.

    Raises
    ------
    ValueError
        Not an integer in [1, 16].
    """
    return check_int_range(bits, name="bits (bits per sample n)", low=MIN_BITS, high=MAX_BITS)


@dataclass(frozen=True)
class FrameHeader:
    """The fixed fields of a frame header, as read (checked by ``unpack_frame``)."""

    version: int
    flags: int
    height: int
    width: int
    bits: int
    pattern_code: int
    metadata_bytes: int
    sample_count: int
    pattern_bits: int

    @property
    def payload_bytes(self) -> int:
        return (self.pattern_bits + self.sample_count * self.bits + 7) // 8

    @property
    def frame_bytes(self) -> int:
        return HEADER_BYTES + self.metadata_bytes + self.payload_bytes + CRC_BYTES


def read_header(data: bytes | bytearray | memoryview) -> FrameHeader:
    """The fixed header fields of ``data`` (magic and length checked, nothing else).

    Parameters
    ----------
    data
        A frame's bytes (at least the fixed header's).

    Returns
    -------
    FrameHeader
        The fields as stored.

    Raises
    ------
    FrameFormatError
        Too short for a header, or not a sparsescan frame (magic).
    TypeError
        ``data`` is not bytes, bytearray or memoryview.
    """
    view = _as_bytes(data)
    if len(view) < HEADER_BYTES + CRC_BYTES:
        raise FrameFormatError(f"truncated frame: {len(view)} bytes, a frame has at least "
                               f"{HEADER_BYTES + CRC_BYTES}")
    if bytes(view[:len(MAGIC)]) != MAGIC:
        raise FrameFormatError("not a sparsescan frame: bad magic (expected \\x89SSF\\r\\n\\x1a\\n)")
    return FrameHeader(*_FIXED.unpack_from(view, len(MAGIC)))


def _as_bytes(data: object) -> memoryview:
    if isinstance(data, (bytes, bytearray, memoryview)):
        view = memoryview(data)
        return view.cast("B") if view.format != "B" or view.ndim != 1 else view
    raise TypeError(f"data must be bytes, bytearray or memoryview; got {type(data).__name__}")




def check_header(header: FrameHeader, length: int) -> str:
    """Check ``header`` against a frame of ``length`` bytes.

    Parameters
    ----------
    header
        The fields :func:`read_header` read.
    length
        The frame's whole length in bytes.

    Returns
    -------
    str
        Its pattern kind's name: "none", "representatives", "full" or "predicted".

    Raises
    ------
    FrameFormatError
        A field out of range or sizes that disagree with ``length``, named.
    """
    if header.flags & ~_KNOWN_FLAGS:
        raise FrameFormatError(f"unknown header flags 0x{header.flags:04x}; this reader knows 0x{_KNOWN_FLAGS:04x}")
    height, width = header.height, header.width
    if height < 1 or width < 1 or height * width > MAX_PIXELS:
        raise FrameFormatError(f"image size {height}x{width} is outside 1..{MAX_PIXELS} pixels")
    size = height * width
    if not MIN_BITS <= header.bits <= MAX_BITS:
        raise FrameFormatError(f"bits per sample {header.bits} is outside [{MIN_BITS}, {MAX_BITS}]")
    if header.pattern_code not in _PATTERN_NAMES:
        raise FrameFormatError(f"unknown pattern kind {header.pattern_code}; known: {PATTERN_CODES}")
    kind = _PATTERN_NAMES[header.pattern_code]
    if header.metadata_bytes > MAX_METADATA_BYTES:
        raise FrameFormatError(f"metadata of {header.metadata_bytes} bytes exceeds the cap {MAX_METADATA_BYTES}")
    if header.sample_count > size:
        raise FrameFormatError(f"{header.sample_count} samples cannot fit {height}x{width} = {size} pixels")
    if header.sample_count > MAX_SAMPLES:
        raise FrameFormatError(f"{header.sample_count} samples is more than a frame holds ({MAX_SAMPLES} at "
                               "most, sparsescan.limits)")
    expected_pattern = {"none": 0, "full": size}.get(kind)
    if expected_pattern is not None and header.pattern_bits != expected_pattern:
        raise FrameFormatError(f"pattern '{kind}' has {expected_pattern} pattern bits; the header says {header.pattern_bits}")
    # A "predicted" frame stores no pattern, or (a frame with nothing to predict from) k-NN's S_eta.
    if kind == "representatives" and not 1 <= header.pattern_bits <= size:
        raise FrameFormatError(f"an S_eta bitmap must have 1..{size} bits; the header says {header.pattern_bits}")
    if header.frame_bytes != length:
        what = "truncated payload" if header.frame_bytes > length else "trailing bytes after the payload"
        raise FrameFormatError(f"{what}: the header implies {header.frame_bytes} bytes, the frame has {length}")
    if kind in ("representatives", "predicted") and header.pattern_bits > header.sample_count:
        raise FrameFormatError(f"an S_eta bitmap of {header.pattern_bits} bits has as many pilot samples, more "
                               f"than the header's {header.sample_count} samples")
    return kind


def _parse_metadata(raw: bytes) -> dict:
    try:
        metadata = json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except FrameFormatError:
        raise
    except (ValueError, RecursionError) as exc:  # bad UTF-8, bad JSON, an over-long integer
        raise FrameFormatError(f"the header's metadata is not UTF-8 JSON: {exc}") from None
    if not isinstance(metadata, dict):
        raise FrameFormatError("the header's metadata must be a JSON object")
    sampler, ratio, params = metadata.get("sampler"), metadata.get("ratio_target"), metadata.get("params")
    if not isinstance(sampler, str) or not sampler:
        raise FrameFormatError(f"metadata 'sampler' must be a non-empty string; got {sampler!r}")
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not _finite(ratio):
        raise FrameFormatError(f"metadata 'ratio_target' must be a finite number; got {ratio!r}")
    if not isinstance(params, dict):
        raise FrameFormatError(f"metadata 'params' must be a JSON object; got {type(params).__name__}")
    return {"sampler": sampler, "ratio_target": float(ratio), "params": params}


def _finite(number) -> bool:
    try:
        return math.isfinite(number)
    except OverflowError:  # an integer too large for a float
        return False


def _refuse_constant(name: str):
    raise FrameFormatError(f"the header's metadata holds {name}, which a frame never stores")

