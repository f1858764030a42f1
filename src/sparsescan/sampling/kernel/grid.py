"""Pilot grid positions (eq. 25-26, start offset of Sec. IV-C; docs/kernel.md §1); mirrors grid.rs.

Reading of the paper: eq. 26's index range ``i in {1..floor(L/step)}`` gives 7 positions on the
25-pixel side of Fig. 6, where Sec. IV-C shows 8 with "the starting index 2 (= 1 + step/2)"; we
follow Sec. IV-C, whose offset also centres the grid (``phase="centred"``, the default).

``phase="origin"`` starts at the first pixel, positions ``ceil(i*step)`` (MATLAB's ``1:step:L``
rounded up, 0-based). It is the phase that reproduces Table V's "Uniform grid" row to every printed
digit on the ThirdSize images (tests/test_grid.py); the centred phase does not. The Rust kernel
receives the pilot grid as rows/cols from Python, so the phase needs no native counterpart.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validate import check_choice, check_fraction

#: Where the grid starts on each axis: Sec. IV-C's centred offset, or the first pixel.
GRID_PHASES = ("centred", "origin")


def grid_step(ratio: float) -> float:
    """step = sqrt(1 / ratio) (eq. 25 with alpha * xi replaced by the grid's own ratio)."""
    ratio = check_fraction(ratio, name="ratio")
    return math.sqrt(1.0 / ratio)


def grid_positions(length: int, ratio: float, phase: str = "centred") -> np.ndarray:
    """0-based grid positions inside an axis of ``length`` pixels: ``floor(step/2 + i*step)``
    (``phase="centred"``) or ``ceil(i*step)`` (``phase="origin"``), i = 0, 1, ..."""
    step = grid_step(ratio)
    check_choice(phase, name="phase", choices=GRID_PHASES)
    if isinstance(length, bool) or not isinstance(length, (int, np.integer)) or length < 1:
        raise ValueError(f"length must be a positive integer; got {length!r}")
    if phase == "centred":
        count = int(math.floor((length - 0.5 * step) / step)) + 2
        positions = np.floor(0.5 * step + np.arange(max(count, 0), dtype=np.float64) * step)
    else:
        # ceil(i*step) <= length - 1 iff i*step <= length - 1; one more index absorbs rounding.
        count = int(math.floor((length - 1) / step)) + 2
        positions = np.ceil(np.arange(count, dtype=np.float64) * step)
    return positions[positions <= length - 1].astype(np.int64)


def grid_axes(shape: tuple[int, int], ratio: float, *, minimum: int = 1,
              phase: str = "centred") -> tuple[np.ndarray, np.ndarray]:
    """Row and column positions of the grid on an (H, W) image, each at least ``minimum`` long
    (the kernel's ``pilot_axis`` is ``minimum=2``: one position has no gradient)."""
    rows = grid_positions(shape[0], ratio, phase)
    cols = grid_positions(shape[1], ratio, phase)
    if rows.size < minimum or cols.size < minimum:
        raise ValueError(
            f"the image {shape[0]}x{shape[1]} is too small for a grid of step {grid_step(ratio):.3f} "
            f"(ratio {ratio:g}): it needs at least {minimum} grid positions on each axis; "
            "use a larger ratio or a larger image"
        )
    return rows, cols


#: Patterns up to this many positions are kept (16 of them, at most 128 MiB): a frame loop samples
#: the same grid every frame, and a grid is a predetermined pattern (t_pos = 0, Sec. III-A).
_CACHED_PATTERN_SIZE = 1 << 20


def grid_pattern(shape: tuple[int, int], ratio: float, *, minimum: int = 1,
                 phase: str = "centred") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows, cols, flat indices in raster order) of the grid on an (H, W) image, read-only.

    The same arguments give the same arrays: patterns of up to ``_CACHED_PATTERN_SIZE`` positions
    are computed once and kept (the last 16 computed), so a sampler run frame after frame does not
    rebuild its grid.
    """
    key = (shape, ratio, minimum, phase)
    try:
        kept = _KEPT_PATTERNS.get(key)
    except TypeError:  # an unhashable argument: the checks below say what is wrong with it
        kept = None
    if kept is not None:
        return kept
    rows, cols = grid_axes(shape, ratio, minimum=minimum, phase=phase)
    indices = grid_indices(rows, cols, shape[1])
    if indices.size > _CACHED_PATTERN_SIZE:
        return rows, cols, indices
    for array in (rows, cols, indices):
        array.setflags(write=False)
    if len(_KEPT_PATTERNS) >= _KEPT_PATTERN_COUNT:
        del _KEPT_PATTERNS[next(iter(_KEPT_PATTERNS))]
    _KEPT_PATTERNS[(tuple(int(n) for n in shape), float(ratio), int(minimum), phase)] = (rows, cols, indices)
    return rows, cols, indices


_KEPT_PATTERN_COUNT = 16
_KEPT_PATTERNS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def grid_indices(rows: np.ndarray, cols: np.ndarray, width: int) -> np.ndarray:
    """Flat indices of the grid in raster order (eq. 26: i = row * W + col)."""
    return (rows[:, None] * width + cols[None, :]).ravel()
