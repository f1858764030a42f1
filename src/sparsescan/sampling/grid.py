"""Uniform grid sampling, eq. 25-26, with the start offset of Sec. IV-C.

``step = sqrt(1 / ratio)`` on both axes; on an axis of length L the 0-based positions are
``floor(step/2 + i*step)`` for i = 0, 1, ... while inside the image. Reading of the paper: eq. 26's
index range ``i in {1..floor(L/step)}`` gives 7 positions on the 25-pixel side of Fig. 6, where
Sec. IV-C shows 8 with "the starting index 2 (= 1 + step/2)"; we follow Sec. IV-C, whose offset
also centres the grid (``phase="centred"``, the default). ``phase="origin"`` starts at the first
pixel, ``ceil(i*step)``: the phase that reproduces Table V's grid row (see kernel/grid.py). The
achieved ratio therefore differs from the nominal one by the rounding of
the position count on each axis (reported by ``Acquisition.ratio_achieved``).

``GridOptions`` is the grid's options record; ``measure_grid`` samples with a checked record and
``sample_grid`` is the same with keyword options.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import RngLike
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..sensor import SimulatedLidar
from .declarations import PHASE, RATIO, check_record
from .kernel.grid import grid_pattern, grid_step


@dataclass(frozen=True)
class GridOptions(OptionsRecord):
    """The options of the uniform grid; see :func:`sample_grid`."""

    ratio: float = option(**RATIO)
    phase: str = option("centred", **PHASE)


def sample_grid(lidar: SimulatedLidar, *, ratio: float, phase: str = "centred") -> Acquisition:
    """Measure the uniform grid of ``ratio``; its pattern needs no storage (eq. 20)."""
    return measure_grid(lidar, GridOptions.from_options({"ratio": ratio, "phase": phase}, owner="sample_grid"))


def measure_grid(lidar: SimulatedLidar, options: GridOptions, rng: RngLike = None) -> Acquisition:
    """:func:`sample_grid` with its options as a checked record (what the registry calls); the
    grid draws nothing, so ``rng`` is unused."""
    options = check_record(options, GridOptions)
    ratio, phase = options.ratio, options.phase
    lidar.reset_clock()
    rows, cols, indices = grid_pattern(lidar.shape, ratio, phase=phase)
    lidar.measure(indices, stage="pilot")
    return Acquisition.measured_by(
        lidar, sampler="grid",
        ratio_target=ratio, pattern_kind="none", params={"ratio": ratio, **phase_params(phase)},
        info={"step": grid_step(ratio), "grid_rows": int(rows.size), "grid_cols": int(cols.size)},
    )


def phase_params(phase: str) -> dict:
    """The phase as a recorded parameter; the default is left out, so that frames and results
    written before the option existed (all centred) read the same."""
    return {} if phase == "centred" else {"phase": phase}
