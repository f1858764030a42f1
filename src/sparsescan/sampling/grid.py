"""Uniform grid sampling, eq. 25-26, with the start offset of Sec. IV-C.

``step = sqrt(1 / ratio)`` on both axes; on an axis of length L the 0-based positions are
``floor(step/2 + i*step)`` for i = 0, 1, ... while inside the image. Reading of the paper: eq. 26's
index range ``i in {1..floor(L/step)}`` gives 7 positions on the 25-pixel side of Fig. 6, where
Sec. IV-C shows 8 with "the starting index 2 (= 1 + step/2)"; we follow Sec. IV-C, whose offset
also centres the grid (``phase="centred"``, the default). ``phase="origin"`` starts at the first
pixel, ``ceil(i*step)``: the phase that reproduces Table V's grid row (see kernel/grid.py). The
achieved ratio therefore differs from the nominal one by the rounding of
the position count on each axis (reported by ``Acquisition.ratio_achieved``).

``GridOptions`` is the grid's options record and ``grid_sampler`` its entry.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .._validate import RngLike
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import PHASE, RATIO, fraction_param, phase_param
from .kernel.grid import grid_pattern, grid_step
from .sampler import PatternLayout, SamplerResult, declares


@dataclass(frozen=True)
class GridOptions(OptionsRecord):
    """The options of the uniform grid (:data:`grid_sampler`)."""

    ratio: float = option(**RATIO)
    phase: str = option("centred", **PHASE)


def grid_layout(params: Mapping[str, Any]) -> PatternLayout:
    """The grid a stored grid frame's params fix."""
    return PatternLayout(fraction_param(params, "ratio"), phase=phase_param(params))


@declares("grid", GridOptions, pattern_kind="none", memory_model="grid", randomised=False, layout=grid_layout,
          label="Uniform grid", help="Uniform grid of eq. 25-26; its pattern costs nothing to store (eq. 20).")
def grid_sampler(lidar: SimulatedLidar, options: GridOptions, rng: RngLike) -> SamplerResult:
    """Measure the uniform grid of ``options.ratio``; it draws nothing, so ``rng`` is unused."""
    lidar.reset_clock()
    rows, cols, indices = grid_pattern(lidar.shape, options.ratio, phase=options.phase)
    lidar.measure(indices, stage="pilot")
    return SamplerResult(options.ratio, info={"step": grid_step(options.ratio), "grid_rows": int(rows.size),
                                              "grid_cols": int(cols.size)})


__all__ = ["GridOptions", "grid_layout", "grid_sampler"]
