"""The sparsescan frame format (``.ssf``): one sampled frame as bytes, exactly G(xi, n, S) bits of
payload behind a small header. The format is specified on the documentation's "frame container" page; this module is its
reference encoder and decoder.

The payload holds what eq. 15, 20 and 31 count and nothing else: the pattern code (nothing for a
grid, the S_eta bitmap for the k-NN sampler, the N-bit map for an irregular pattern) followed by the
samples quantised to n bits, in the *canonical order* the decoder regenerates from the pattern:

- grid ("none"): raster order of the grid of ``params["ratio"]``;
- k-NN ("representatives"): the pilot grid in raster order, then the k-NN expansion of S_eta in
  emission order (the "native kernel" page, sections 1 and 6);
- irregular ("full"): raster order of the N-bit map;
- temporal plan ("predicted"): raster order of the plan, which the decoder rebuilds itself from
  the previous decoded frame and the current pose (``unpack_frame(data, previous=..., pose=...)``)
  through the sampler's registry entry (its ``replan``): no pattern bits at all.

How each sampler's positions are rebuilt is its registry entry's ``layout``
(:mod:`sparsescan.sampling.registry`). The package is laid out by concern: ``header`` (fixed
fields, metadata, size checks), ``quantization`` (the n-bit codes), ``positions`` (canonical
positions), ``frame`` (the decoded frame), ``codec`` (pack and unpack), ``files`` (reading and
writing ``.ssf`` files).

Decoding trusts nothing: every size is checked against the bytes actually present before anything
is allocated, the image is capped at ``MAX_PIXELS`` and the samples at ``MAX_SAMPLES``
(:mod:`sparsescan.limits`), and every failure is a :class:`FrameFormatError` (a ``ValueError``)
that says what is wrong.
"""

from __future__ import annotations

from .codec import pack_frame, unpack_frame
from .frame import Frame
from .files import read_frame, write_frame
from .header import (CRC_BYTES, FLAG_NO_ECHO, HEADER_BYTES, MAGIC, MAX_BITS, MAX_FRAME_BYTES,
                     MAX_METADATA_BYTES, MAX_PIXELS, MAX_SAMPLES, MIN_BITS, PATTERN_CODES, VERSION,
                     FrameFormatError, FrameHeader, check_frame_bits, read_header)
from .positions import EXPANSION_CHUNK, pattern_layout
from .quantization import dequantize, quantize

__all__ = ["CRC_BYTES", "EXPANSION_CHUNK", "FLAG_NO_ECHO", "Frame", "FrameFormatError", "FrameHeader",
           "HEADER_BYTES", "MAGIC", "MAX_BITS", "MAX_FRAME_BYTES", "MAX_METADATA_BYTES", "MAX_PIXELS",
           "MAX_SAMPLES", "MIN_BITS", "PATTERN_CODES", "VERSION", "check_frame_bits", "dequantize",
           "pack_frame",
           "pattern_layout", "quantize", "read_frame", "read_header", "unpack_frame", "write_frame"]
