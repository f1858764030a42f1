"""Depth out: a dense depth map written as ``.npy`` (float64 as is) or as a gray PNG.

The PNG holds ``round(clip(z, 0, 1) * (2**bits - 1))`` in 8 or 16 bits, so ``value / (2**bits -
1)`` is the normalised depth again (8 bits: the Middlebury scale, value / 255).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..files import written_output

#: The files a depth map is written as.
DEPTH_OUTPUT_SUFFIXES = (".png", ".npy")
#: The bit depths a PNG depth map may have.
PNG_BITS = (8, 16)


def write_depth_map(path: str | os.PathLike[str], depth: ArrayLike, *, png_bits: int = 8) -> str:
    """Write ``depth`` (normalised, (H, W)) to ``path``, by its extension.

    Parameters
    ----------
    path
        ``DEPTH.npy`` (float64 as is) or ``DEPTH.png`` (gray, ``png_bits`` bits).
    depth
        The depth map, normalised to [0, 1] (values outside are clipped in a PNG).
    png_bits
        8 or 16, for a PNG.

    Returns
    -------
    str
        What was written, in words ("png 8-bit (value / 255 = normalised depth)").

    Raises
    ------
    ValueError
        An extension other than .png or .npy, ``png_bits`` other than 8 or 16, or a depth that
        is not 2-D.
    OSError
        When the file cannot be written.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in DEPTH_OUTPUT_SUFFIXES:
        raise ValueError(f"the output must end in .png or .npy; got {str(path)!r}")
    if isinstance(png_bits, bool) or png_bits not in PNG_BITS:
        raise ValueError(f"png_bits must be 8 or 16; got {png_bits!r}")
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"depth must be a 2-D map (H, W); got shape {depth.shape}")
    if suffix == ".npy":
        with written_output(path) as scratch:
            np.save(scratch, depth)
        return "npy float64 (normalised depth)"
    import imageio.v3 as iio

    peak = 2**png_bits - 1
    scaled = np.rint(np.clip(np.nan_to_num(depth, nan=0.0), 0.0, 1.0) * peak)
    scaled = scaled.astype(np.uint8 if png_bits == 8 else np.uint16)
    with written_output(path) as scratch:
        iio.imwrite(scratch, scaled)
    return f"png {png_bits}-bit (value / {peak} = normalised depth)"


__all__ = ["DEPTH_OUTPUT_SUFFIXES", "PNG_BITS", "write_depth_map"]
