"""The frame-time bounds of eq. 9-10 along a scan order, and the budget test of eq. 11."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .._validate import check_choice, check_positive_real
from ..acquisition import Acquisition
from .scan_orders import scan_order
from .scanner import ScannerModel, _profile_time

#: Execution of the six steps of one measurement: "sequential" (eq. 9-c) or "pipelined" (eq. 9-b).
EXECUTIONS = ("sequential", "pipelined")



def frame_budget_s(fps: object) -> float:
    """The frame budget T = 1/fps in seconds (eq. 12).

    Parameters
    ----------
    fps
        The frame rate, a finite real number > 0.

    Returns
    -------
    float
        ``1 / fps``.

    Raises
    ------
    ValueError
        ``fps`` is not a finite number > 0, or so small that 1/fps is no finite number of seconds
        (5e-324 gives inf).
    """
    fps = check_positive_real(fps, name="fps")
    budget = 1.0 / fps
    if not math.isfinite(budget):
        raise ValueError(f"fps must be at least {1.0 / 1.7976931348623157e308:.3g} (its frame budget 1/fps must be "
                         f"a finite number of seconds); got {fps!r}")
    return budget

@dataclass(frozen=True)
class StageTiming:
    """The share of one stage (pilot, refinement, ...) in the frame time."""

    name: str
    count: int
    t_pos_s: float
    t_scan_s: float
    upper_s: float
    lower_s: float
    travel_deg: tuple[float, float]


@dataclass(frozen=True)
class FrameTiming:
    """Bounds on the time to acquire one frame (eq. 9-10) and where the time goes.

    ``upper_s`` is eq. 10 with sequential steps (eq. 9-c, sum of sums); ``lower_s`` with pipelined
    steps (eq. 9-b, sum of per-measurement maxima). ``travel_deg`` is the mirrors' total angular
    travel (horizontal, vertical); ``moves`` counts point-to-point moves (each with settling),
    ``sweeps`` the runs measured on the fly.
    """

    count: int
    order: str
    upper_s: float
    lower_s: float
    t_pos_s: float
    t_scan_s: float
    t_tof_s: float
    t_fixed_s: float
    travel_deg: tuple[float, float]
    moves: int
    sweeps: int
    stages: tuple[StageTiming, ...] = field(default_factory=tuple)

    @property
    def total_travel_deg(self) -> float:
        return float(self.travel_deg[0] + self.travel_deg[1])

    @property
    def bottleneck(self) -> str:
        """The step that takes most of the sequential frame time: "t_pos", "t_scan", "t_TOF" or
        "t_emit+t_calc+t_read"."""
        shares = {"t_pos": self.t_pos_s, "t_scan": self.t_scan_s, "t_TOF": self.t_tof_s,
                  "t_emit+t_calc+t_read": self.t_fixed_s}
        return max(shares, key=lambda name: shares[name])

    def fits(self, budget_s: float, *, execution: str = "sequential") -> bool:
        """Whether the frame fits ``budget_s`` (eq. 11).

        "sequential" (default) asks whether it certainly fits: the upper bound is within the
        budget. "pipelined" asks whether it can fit at all: the lower bound is.
        """
        budget_s = check_positive_real(budget_s, name="budget_s")
        check_choice(execution, name="execution", choices=EXECUTIONS)
        return (self.upper_s if execution == "sequential" else self.lower_s) <= budget_s

    def verdict(self, budget_s: float) -> str:
        """"fits" (even sequentially), "fits only if pipelined", or "does not fit"."""
        if self.fits(budget_s):
            return "fits"
        if self.fits(budget_s, execution="pipelined"):
            return "fits only if pipelined"
        return "does not fit"

    def as_dict(self) -> dict:
        return {
            "count": self.count, "order": self.order, "upper_s": self.upper_s,
            "lower_s": self.lower_s, "t_pos_s": self.t_pos_s, "t_scan_s": self.t_scan_s,
            "t_tof_s": self.t_tof_s, "t_fixed_s": self.t_fixed_s,
            "travel_deg": list(self.travel_deg), "moves": self.moves, "sweeps": self.sweeps,
            "bottleneck": self.bottleneck,
            "stages": [{"name": s.name, "count": s.count, "t_pos_s": s.t_pos_s,
                        "t_scan_s": s.t_scan_s, "upper_s": s.upper_s, "lower_s": s.lower_s,
                        "travel_deg": list(s.travel_deg)} for s in self.stages],
        }


def frame_timing(acquisition: Acquisition, scanner: ScannerModel | None = None, *,
                 order: str = "stage-serpentine") -> FrameTiming:
    """The frame-time bounds of ``acquisition`` on ``scanner`` along the scan ``order``.

    The mirrors start at rest on the first pixel (row 0, column 0) of the field of view.
    """
    scanner = ScannerModel() if scanner is None else scanner
    if not isinstance(scanner, ScannerModel):
        raise TypeError(f"scanner must be a ScannerModel; got {type(scanner).__name__}")
    visited, stage_of = scan_order(acquisition, order=order)
    count = int(visited.size)
    rows, cols = np.divmod(visited, acquisition.shape[1])
    horizontal, vertical = scanner.pixel_angles_deg(rows, cols, acquisition.shape)
    home_h, home_v = scanner.pixel_angles_deg(0, 0, acquisition.shape)

    t_scan, in_sweep, moved, travel_h, travel_v = _scan_times(scanner, rows, stage_of, horizontal, vertical,
                                                       float(home_h), float(home_v))

    sorter = np.argsort(acquisition.indices, kind="stable")
    values = acquisition.values[sorter[np.searchsorted(acquisition.indices, visited, sorter=sorter)]]
    t_tof = scanner.time_of_flight_s(values)

    t_pos = np.zeros(count)
    stage_pos = np.array([s.t_pos_s for s in acquisition.stages], dtype=np.float64)
    if count:
        first_of_stage = np.r_[True, stage_of[1:] != stage_of[:-1]]
        t_pos[first_of_stage] = stage_pos[stage_of[first_of_stage]]
    fixed = scanner.t_emit_s + scanner.t_calc_s + scanner.t_read_s
    per_upper = t_pos + t_scan + t_tof + fixed
    per_lower = np.maximum.reduce([t_pos, t_scan, t_tof, np.full(count, scanner.t_emit_s),
                                   np.full(count, scanner.t_calc_s), np.full(count, scanner.t_read_s)])
    # Stages with no measurement still spent their t_pos: the controller waited for them.
    idle_pos = float(sum(s.t_pos_s for number, s in enumerate(acquisition.stages)
                         if not np.any(stage_of == number)))

    stages = []
    for number, stage in enumerate(acquisition.stages):
        mine = stage_of == number
        stages.append(StageTiming(
            name=stage.name, count=int(mine.sum()), t_pos_s=float(stage.t_pos_s),
            t_scan_s=_sum(t_scan[mine]),
            upper_s=_sum(per_upper[mine]) + (0.0 if mine.any() else float(stage.t_pos_s)),
            lower_s=_sum(per_lower[mine]) + (0.0 if mine.any() else float(stage.t_pos_s)),
            travel_deg=(_sum(travel_h[mine]), _sum(travel_v[mine]))))
    return FrameTiming(
        count=count, order=order, upper_s=_sum(per_upper) + idle_pos,
        lower_s=_sum(per_lower) + idle_pos, t_pos_s=acquisition.t_pos_s, t_scan_s=_sum(t_scan),
        t_tof_s=_sum(t_tof), t_fixed_s=fixed * count,
        travel_deg=(_sum(travel_h), _sum(travel_v)),
        moves=int((~in_sweep & moved).sum()), sweeps=_count_sweeps(in_sweep),
        stages=tuple(stages))


def _sum(values: np.ndarray) -> float:
    return float(np.sum(values)) if values.size else 0.0


def _count_sweeps(in_sweep: np.ndarray) -> int:
    """Runs with at least one target measured on the fly."""
    if not in_sweep.size:
        return 0
    starts = in_sweep & ~np.r_[False, in_sweep[:-1]]
    return int(starts.sum())


def _scan_times(scanner: ScannerModel, rows, stage_of, horizontal, vertical, home_h: float, home_v: float):
    """Per target: t_scan, whether it was measured on the fly, whether the mirrors moved to reach
    it, and the travel (h, v) into it."""
    count = rows.size
    if count == 0:
        empty = np.zeros(0)
        return empty, np.zeros(0, dtype=bool), np.zeros(0, dtype=bool), empty, empty
    prev_h = np.r_[home_h, horizontal[:-1]]
    prev_v = np.r_[home_v, vertical[:-1]]
    step_h = horizontal - prev_h
    step_v = vertical - prev_v
    in_sweep = np.zeros(count, dtype=bool)
    if scanner.fire_on_the_fly and count > 1:
        # A target continues the run of the target before it when it lies on the same row, in the
        # same stage (between stages the mirrors wait, at rest, for the next positions), and the
        # fast mirror keeps its direction; the run's second target fixes that direction.
        same_row = np.r_[False, (rows[1:] == rows[:-1]) & (stage_of[1:] == stage_of[:-1])]
        direction = np.sign(step_h)
        same_direction = np.r_[False, direction[1:] == direction[:-1]]
        for k in range(1, count):
            in_sweep[k] = same_row[k] and (not in_sweep[k - 1] or same_direction[k])
    # Run bookkeeping: where each target's run starts and how far along the run it is.
    run_start = np.maximum.accumulate(np.where(~in_sweep, np.arange(count), 0))
    along = np.abs(horizontal - horizontal[run_start])
    run_id = np.cumsum(~in_sweep) - 1
    run_length = np.zeros(int(run_id[-1]) + 1)
    np.maximum.at(run_length, run_id, along)
    total = run_length[run_id]
    speed, accel = scanner.max_speed_deg_s[0], scanner.max_accel_deg_s2[0]
    passed = _profile_time(along, total, speed, accel)
    previous_passed = np.r_[0.0, passed[:-1]]
    sweep_time = np.where(in_sweep, passed - previous_passed, 0.0)
    point_to_point = np.maximum(scanner.move_time_s(step_h, axis=0), scanner.move_time_s(step_v, axis=1))
    moved = (step_h != 0) | (step_v != 0)
    approach = np.where(moved, point_to_point + scanner.settle_s, 0.0)
    t_scan = np.where(in_sweep, sweep_time, approach)
    return t_scan, in_sweep, moved, np.abs(step_h), np.abs(step_v)


def max_fps(timing: FrameTiming, *, execution: str = "sequential") -> float:
    """The highest frame rate the frame's bound allows (inf for an empty, free frame)."""
    check_choice(execution, name="execution", choices=EXECUTIONS)
    bound = timing.upper_s if execution == "sequential" else timing.lower_s
    return math.inf if bound <= 0 else 1.0 / bound


__all__ = ["EXECUTIONS", "FrameTiming", "StageTiming", "frame_timing", "max_fps"]
