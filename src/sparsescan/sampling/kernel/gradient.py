"""Gradient magnitude of the pilot image (eq. 5; docs/kernel.md §2); mirrors gradient.rs."""

from __future__ import annotations

import numpy as np


def gradient_magnitude(x: np.typing.ArrayLike) -> np.typing.NDArray[np.float64]:
    """|grad x| = sqrt(gx^2 + gy^2) with MATLAB/numpy ``gradient`` differences (eq. 5).

    Central differences inside, one-sided at the borders; an axis of length 1 has zero gradient.
    A no-return (NaN) is unknown, not a depth: it takes the place of the image's outside, so a
    known pixel beside one takes the one-sided difference towards its known neighbour (0 when
    it has none along that axis), and an unknown pixel has gradient 0. Counting a no-return as
    0.0 instead put large gradients on the edge of every unknown region and drew the refinement
    onto pixels that carry no depth (issue 23 item 6).

    The square root is single precision (docs/kernel.md §2, v1.2): ``a = float64(sqrt(float32(gx^2
    + gy^2)))``, both steps correctly rounded by IEEE 754, so the kernel's ``sqrtps`` gives the same
    bits; a squared sum beyond float32's range becomes +inf, which the tau solvers refuse.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x must be a 2-D array; got shape {x.shape}")
    known = ~np.isnan(x)
    values = np.where(known, x, 0.0)
    gx = _axis_difference(values, known, axis=1)
    gy = _axis_difference(values, known, axis=0)
    with np.errstate(over="ignore"):  # beyond float32's range: +inf, refused downstream
        squared = (gx * gx + gy * gy).astype(np.float32)
    return np.where(known, np.sqrt(squared).astype(np.float64), 0.0)


def _axis_difference(x: np.ndarray, known: np.ndarray, *, axis: int) -> np.ndarray:
    """The difference along ``axis``: ``(next - previous) / 2`` where both neighbours are known,
    ``next - x`` or ``x - previous`` where only one is, 0 where neither is (outside counts as
    unknown)."""
    moved = np.moveaxis(x, axis, -1)
    moved_known = np.moveaxis(known, axis, -1)
    pad = [(0, 0)] * (moved.ndim - 1) + [(1, 1)]
    padded = np.pad(moved, pad)
    padded_known = np.pad(moved_known, pad, constant_values=False)
    previous, following = padded[..., :-2], padded[..., 2:]
    has_previous, has_following = padded_known[..., :-2], padded_known[..., 2:]
    central = (following - previous) / 2.0
    forward = following - moved
    backward = moved - previous
    out = np.where(has_previous & has_following, central,
                   np.where(has_following, forward, np.where(has_previous, backward, 0.0)))
    return np.moveaxis(out, -1, axis)
