"""The LiDAR timing model of Sec. III-A (eq. 9-12): how long one frame takes to acquire.

Every measurement k costs six times (eq. 9): ``t_pos`` (the controller decides where to measure),
``t_scan`` (the mirrors move there), ``t_emit``, ``t_TOF``, ``t_calc`` and ``t_read``. Executed
one after another they add up (the upper bound, eq. 9-c); perfectly pipelined only the slowest
step of each measurement counts (the lower bound, eq. 9-b). Summed over the frame (eq. 10) the
two bounds bracket the frame time, which must stay below the frame budget T (eq. 11), e.g. 33 ms
at 30 frames per second.

Where each time comes from here:

- ``t_pos``: measured. :class:`~sparsescan.sensor.SimulatedLidar` records, for every stage, the
  sampler's compute time before it asked for that stage's positions. Our reading of eq. 10: the
  controller decides a whole stage's positions, then scans them, so the stage's ``t_pos`` is
  spent before the stage's *first* measurement (it is that measurement's ``t_pos``; the others in
  the stage have ``t_pos = 0``). A predetermined grid thus costs almost nothing (eq. 12's remark),
  while a refinement stage that waits for an intermediate reconstruction pays for it once.
- ``t_scan``: a two-mirror scanner (one mirror per axis, as the paper's ref. [11]), modelled by
  :class:`ScannerModel` along the scan order chosen by ``order``.
- ``t_TOF = 2 d / c``, with the normalised depth mapped to metres by the scanner's depth range; a
  no-return waits for the whole listening window ``2 d_max / c``.
- ``t_emit``, ``t_calc``, ``t_read``: constants of the scanner (the paper: "likely to be fixed").

The package is split by concern: :mod:`.scanner` (the mirror scanner model), :mod:`.scan_orders`
(the order the positions are visited in), :mod:`.frame_time` (the bounds of eq. 9-10 and the
budget test of eq. 11), :mod:`.sampler_timing` (eq. 12 sampler by sampler) and
:mod:`.scanner_fit` (the scanner change that makes a frame fit).
"""

from __future__ import annotations

from .frame_time import EXECUTIONS, FrameTiming, StageTiming, frame_budget_s, frame_timing, max_fps
from .sampler_timing import DEMONSTRATION_SAMPLERS, SamplerTiming, timing_by_sampler
from .scan_orders import ORDERS, scan_order
from .scanner import ScannerModel
from .scanner import _profile_time as _profile_time  # the tests check the mirror profile directly
from .scanner_fit import FIT_PARAMETERS, ScannerChange, scanner_change_to_fit

__all__ = ["DEMONSTRATION_SAMPLERS", "EXECUTIONS", "FIT_PARAMETERS", "FrameTiming", "ORDERS", "SamplerTiming",
           "ScannerChange", "ScannerModel", "StageTiming", "frame_timing", "max_fps", "scan_order",
           "scanner_change_to_fit", "timing_by_sampler"]
