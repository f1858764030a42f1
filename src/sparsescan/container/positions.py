"""Canonical positions: the sample positions, in the order the codec stores them, that a pattern's
code and its sampler's parameters regenerate (the pilot grid, the banded k-NN expansion of S_eta,
an irregular pattern's N-bit map).

How a pattern's positions are rebuilt is the sampler's registry entry (its ``layout``: the
(pilot) grid's ratio and the k-NN neighbourhood); an irregular pattern stores its own N-bit map.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..acquisition import Acquisition

if TYPE_CHECKING:  # the registry imports the samplers; the codec reads it lazily
    from ..sampling.registry import PatternLayout
from .header import FrameFormatError, FrameHeader


#: Whose S_eta a "predicted" frame with pattern bits stores: a temporal sampler's frame on a first
#: frame, a lost pose or a scene cut is the k-NN sampler's (sparsescan.sampling.temporal).
FALLBACK_SAMPLER = "knn"


def pattern_layout(sampler: str, kind: str, params: dict[str, Any]) -> PatternLayout:
    """The registry's layout of ``sampler``'s pattern for ``params``.

    Parameters
    ----------
    sampler
        The sampler's registry name, as the frame's metadata gives it.
    kind
        The header's pattern kind ("none" or "representatives").
    params
        The sampler's parameters from the metadata.

    Returns
    -------
    PatternLayout
        The (pilot) grid's ratio, its minimum size, and the k-NN neighbourhood.

    Raises
    ------
    FrameFormatError
        A sampler the registry cannot rebuild this kind of pattern for, or parameters its layout
        refuses.
    """
    from ..sampling.registry import SAMPLERS

    entry = SAMPLERS.get(sampler)
    if entry is None or entry.layout is None:
        rebuildable = ", ".join(name for name, e in SAMPLERS.items() if e.pattern_kind == kind)
        raise FrameFormatError(f"the positions of pattern {kind!r} are rebuilt by the sampler that made them; "
                               f"{sampler!r} is not one of those registered for it ({rebuildable})")
    if entry.pattern_kind != kind:
        raise FrameFormatError(f"sampler {sampler!r} stores pattern {entry.pattern_kind!r}; the frame says {kind!r}")
    try:
        return entry.layout(params)
    except (ValueError, TypeError, ArithmeticError) as exc:
        raise FrameFormatError(str(exc)) from None


def _axis_count_bound(length: int, ratio: float) -> int:
    """At most this many grid positions on an axis, and at least this many minus two."""
    step = math.sqrt(1.0 / ratio) if ratio > 0.0 else math.inf
    if not math.isfinite(step):
        raise FrameFormatError(f"grid ratio {ratio!r} is too small: its step sqrt(1/ratio) overflows")
    return max(int(math.floor((length - 0.5 * step) / step)) + 2, 0)


def _grid(shape: tuple[int, int], ratio: float, *, minimum: int, limit: int, phase: str = "centred"):
    """The grid's (rows, cols), refusing before allocating when it must exceed ``limit`` points."""
    from ..sampling.kernel.grid import grid_positions

    bounds = [_axis_count_bound(length, ratio) for length in shape]
    if any(b - 2 > limit for b in bounds) or max(bounds[0] - 2, 0) * max(bounds[1] - 2, 0) > limit:
        raise FrameFormatError(
            f"the grid of ratio {ratio:g} on {shape[0]}x{shape[1]} has more positions than the "
            f"frame's {limit}")
    rows, cols = grid_positions(shape[0], ratio, phase), grid_positions(shape[1], ratio, phase)
    if rows.size < minimum or cols.size < minimum:
        raise FrameFormatError(
            f"the grid of ratio {ratio:g} has fewer than {minimum} positions on an axis of "
            f"{shape[0]}x{shape[1]}")
    return rows, cols



#: Representatives expanded per band of ``_representatives_positions`` (see below).
EXPANSION_CHUNK = 1 << 18


def _expander():
    """The k-NN expansion to run band by band: the Rust kernel when built (linear, about 20x the
    numpy reference's speed, which sorts to drop repeats), else the numpy reference. Both emit
    the same positions in the same order (docs/kernel.md §6)."""
    from ..engine import native_function

    native = native_function("expand_representatives")
    if native is not None:
        return lambda mask, rows, cols, neighbourhood, shape: native(mask, rows, cols, neighbourhood, shape)
    from ..sampling.kernel.expand import expand_representatives

    return expand_representatives


def _representatives_positions(shape, neighbourhood: str, selected: np.ndarray, rows, cols, *,
                               limit: int | None = None,
                               chunk: int = EXPANSION_CHUNK) -> tuple[np.ndarray, int]:
    """Pilot raster then the k-NN expansion of ``selected``; refuses once it passes ``limit`` positions.

    A one-shot expansion holds k candidates per selected representative before removing repeats:
    up to 8 x 4 bytes per S_eta bit, so a hostile 8 MB bitmap of ones would need ~2 GB. The
    expansion is therefore run a band of pilot rows at a time, with the pilot rows either side of
    the band passed along unselected (the pilot-pixel test needs them). A neighbour lies at most one
    pixel from its representative, and every band but the last spans at least two pilot rows, so
    only consecutive bands can emit the same pixel, and only in the pixel rows between the last
    pilot row of one band and the first of the next: dropping from the head of each band what the
    tail of the previous one emitted gives exactly the one-shot emission order. Time and memory
    stay linear in the positions kept, and the positions are written once, into one array.
    """
    from ..sampling.kernel.grid import grid_indices

    expand = _expander()
    height, width = shape
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    pilot = grid_indices(rows, cols, width)
    budget = None if limit is None else limit - int(pilot.size)
    selected = np.asarray(selected, dtype=bool).reshape(rows.size, cols.size)
    band = max(2, chunk // max(cols.size, 1))
    pieces, previous_tail, emitted = [pilot], np.zeros(0, dtype=np.int64), 0
    for start in range(0, rows.size, band):
        stop = min(start + band, rows.size)
        low, high = max(start - 1, 0), min(stop + 1, rows.size)
        mask = np.zeros((high - low, cols.size), dtype=bool)
        mask[start - low:stop - low] = selected[start:stop]
        if not mask.any():
            previous_tail = np.zeros(0, dtype=np.int64)
            continue
        found = np.asarray(expand(mask, rows[low:high], cols, neighbourhood, shape), dtype=np.int64)
        if previous_tail.size:
            # The previous band reached at most one pixel row below its last pilot row.
            head = found < previous_tail.max() + 1
            if head.any():
                repeated = np.zeros(found.size, dtype=bool)
                repeated[head] = np.isin(found[head], previous_tail)
                found = found[~repeated]
        emitted += int(found.size)
        if budget is not None and emitted > budget:
            raise FrameFormatError(f"the S_eta expansion gives more positions than the frame's "
                                   f"{limit} samples")
        pieces.append(found)
        # What the next band can repeat: this band's pixels at or below the pixel row above the
        # next band's first pilot row.
        if stop < rows.size:
            previous_tail = found[found >= (rows[stop] - 1) * width]
    return np.concatenate(pieces), int(pilot.size)


def _canonical(acquisition: Acquisition) -> tuple[np.ndarray, np.ndarray | None, int]:
    """Canonical indices, the pattern code to store, and the pilot count."""
    shape = acquisition.shape
    kind = acquisition.pattern_kind
    if kind == "full":
        bitmap = acquisition.mask.ravel()
        return np.flatnonzero(bitmap).astype(np.int64), bitmap, 0
    sampler = acquisition.sampler
    if kind == "predicted":
        if acquisition.pattern_code is None:  # the receiver rebuilds the plan: nothing is stored
            return np.sort(acquisition.indices).astype(np.int64, copy=False), None, 0
        sampler, kind = FALLBACK_SAMPLER, "representatives"  # a frame with nothing to predict from
    layout = pattern_layout(sampler, kind, acquisition.params)
    rows, cols = _grid(shape, layout.grid_ratio, minimum=layout.minimum, phase=layout.phase, limit=acquisition.size)
    if kind == "none":
        from ..sampling.kernel.grid import grid_indices

        return grid_indices(rows, cols, shape[1]), None, int(rows.size * cols.size)
    if acquisition.pattern_code is None:
        raise ValueError("a k-NN acquisition (pattern 'representatives') needs its pattern_code (S_eta)")
    selected = np.asarray(acquisition.pattern_code, dtype=bool).ravel()
    if selected.size != rows.size * cols.size:
        raise ValueError(f"pattern_code has {selected.size} bits but the pilot grid has "
                         f"{rows.size * cols.size} representatives")
    if layout.neighbourhood is None:
        raise ValueError(f"sampler {acquisition.sampler!r}: its layout names no k-NN neighbourhood")
    indices, pilot = _representatives_positions(shape, layout.neighbourhood, selected, rows, cols)
    return indices, selected, pilot


def _replanned(shape: tuple[int, int], sampler: str, params: dict, receiver: dict[str, Any]) -> np.ndarray:
    """The plan of a "predicted" frame, rebuilt from what the receiver holds (``receiver``: its
    previous decoded frame, the current pose and time) by the sampler's registry entry."""
    from ..sampling.registry import SAMPLERS

    entry = SAMPLERS.get(sampler)
    if entry is None or entry.replan is None:
        replanners = ", ".join(name for name, e in SAMPLERS.items() if e.replan is not None)
        raise FrameFormatError(f"a predicted pattern is rebuilt by the temporal sampler that planned it; "
                               f"{sampler!r} is not one of those ({replanners})")
    if receiver.get("previous") is None:
        raise FrameFormatError(f"this {sampler!r} frame's positions are rebuilt from the previous decoded frame "
                               "and the pose: unpack it with previous= (and pose=, timestamp=)")
    try:
        return np.asarray(entry.replan(shape, params, **receiver), dtype=np.int64)
    except ValueError as exc:
        raise FrameFormatError(f"the {sampler!r} plan cannot be rebuilt here: {exc}") from None


def _decode_positions(kind: str, shape: tuple[int, int], sampler: str, params: dict, pattern,
                      header: FrameHeader, receiver: dict[str, Any] | None = None):
    """The canonical positions a frame's pattern and params regenerate (with what the
    ``receiver`` holds, for a predicted pattern), checked against its header."""
    width = shape[1]
    pilot = 0
    if kind == "full":
        indices = np.flatnonzero(pattern).astype(np.int64, copy=False)
    elif kind == "predicted" and header.pattern_bits == 0:
        indices = _replanned(shape, sampler, params, receiver or {})
    elif kind == "none":
        from ..sampling.kernel.grid import grid_indices

        layout = pattern_layout(sampler, kind, params)
        rows, cols = _grid(shape, layout.grid_ratio, minimum=layout.minimum, phase=layout.phase,
                           limit=header.sample_count)
        indices = grid_indices(rows, cols, width).astype(np.int64, copy=False)
        pilot = int(indices.size)
    else:
        if kind == "predicted":  # a temporal sampler's frame with nothing to predict from: k-NN's S_eta
            sampler, kind = FALLBACK_SAMPLER, "representatives"
        layout = pattern_layout(sampler, kind, params)
        rows, cols = _grid(shape, layout.grid_ratio, minimum=layout.minimum, phase=layout.phase,
                           limit=header.pattern_bits)
        if rows.size * cols.size != header.pattern_bits:
            raise FrameFormatError(f"the pilot grid has {rows.size * cols.size} representatives; "
                                   f"the header says {header.pattern_bits} S_eta bits")
        if layout.neighbourhood is None:
            raise FrameFormatError(f"sampler {sampler!r}: its layout names no k-NN neighbourhood")
        indices, pilot = _representatives_positions(shape, layout.neighbourhood, pattern, rows, cols,
                                                    limit=header.sample_count)
    if indices.size != header.sample_count:
        raise FrameFormatError(f"the pattern gives {indices.size} positions; the header says "
                               f"{header.sample_count} samples")
    return indices, pilot

