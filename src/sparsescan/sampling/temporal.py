"""The temporal planner: one sweep, the whole budget placed with the previous frame brought forward.

The k-NN sampler (Alg. 1) needs two sweeps: a pilot grid, then the refinement around it. In a
sequence the previous frame already predicts the current one (:mod:`.bring_forward`), so the
planner places the whole budget before it measures anything and measures it in one sweep:

1. a floor share (``floor_share``, default 0.3) of the budget on the uniform grid (eq. 25-26);
2. the rest on the cells the prediction marks hardest, never on a cell predicted to give no
   return (unless every other cell is taken already). That is ``borders="no-return"``, the
   default; ``borders="undecided"`` relaxes it at region borders: a no-return cell beside a
   predicted return in its row is taken for undecided, and planned as a return at its
   neighbour's depth (:func:`undecided_as_returns`). ``hardness="error+gradient"`` (the default)
   is the sum, in one unit (normalised depth, per cell), of ``"error"``: where the real-time
   reconstruction from the floor grid alone (the biharmonic one,
   :mod:`sparsescan.reconstruct.biharmonic`) would be most wrong on the prediction,
   ``|prediction - biharmonic(prediction at the grid)|``, and ``"gradient"``: the prediction's
   gradient magnitude (the paper's own criterion); ``"bilinear-error"`` is the error with a bilinear
   reconstruction (cheaper, blind to the overshoot a smooth fill has at edges). With "error"
   and "error+gradient" the rest is placed in ``rounds`` equal parts (default 2), each against
   the reconstruction from the grid and the parts placed before it: one pass alone piles every
   sample on the edges the grid misses most, where a few already fix most of the error.
   ``benchmarks/bench_sequences.py --ablation`` measures them on the shared drive and on the
   Ouster recording, and the defaults are chosen there (README, "Sequences"): with floor share
   0.3 and 2 rounds, "error+gradient" gives 0.590x and 0.441x k-NN's mean RMSE on the drive at
   xi = 0.1 and 0.2 (1591 / 849 mm), "error" 0.650x / 0.438x (1753 / 843 mm); on the Ouster
   recording 0.662x / 0.620x against 0.669x / 0.634x. Floor share 0.5 gives 0.621x / 0.505x
   on the drive, with a lower MAE at xi = 0.1 (513 against 672 mm; k-NN's 674), and a stronger
   bound (the grid at 0.5 xi).

The budget is spent exactly: ``floor(xi N + 1/2)`` samples, grid included. On a first frame, a
lost pose, a layout that is not a range image or a scene cut (a time gap, an impossible move;
:func:`.bring_forward.predict_from_previous`) there is nothing to bring forward and the frame is
the k-NN sampler's (``info["fallback"]`` says why). A wrong prediction (a pose off by metres, a
frame of another drive spliced in with a plausible time) costs at most what the floor grid leaves
undone: the frame keeps a grid of ``floor_share * xi``, and the planned cells add to it, so its
error stays within the grid's at ``floor_share * xi`` (the stated bound; tests/test_temporal.py
checks it on both cases, with the default and with floor share 0.5).

The plan reads only what a receiver holds (the previous reconstruction and samples, both poses,
the layout), deterministically, so a receiver rebuilds it bit for bit; the sensor is read only at
the cells planned.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._validate import RngLike
from ..acquisition import Acquisition
from ..options import OptionsRecord, option
from ..reconstruct.biharmonic import biharmonic
from ..sensor import SimulatedLidar
from .bring_forward import Prediction, fill_from_nearest, predict_from_previous
from .declarations import RATIO
from .kernel.grid import grid_pattern
from .knn import KnnOptions, knn_sampler
from .previous import PreviousFrame
from .sampler import SamplerResult, declares

#: The most rounds a plan may take (each one reconstruction of the frame).
MAX_ROUNDS = 8
#: The version of the prediction's and the plan's rules, carried in a temporal frame's params: a
#: receiver refuses a frame planned by other rules (it would rebuild other cells, silently).
#: 2: no-returns estimated without their regions' borders, ``borders`` (default "no-return").
PLAN_VERSION = 2
#: The planner's hardness measures (module docstring).
HARDNESS = ("error", "bilinear-error", "gradient", "error+gradient")
#: What the planner takes a predicted no-return beside a predicted return for (module docstring).
BORDERS = ("no-return", "undecided")


@dataclass(frozen=True)
class TemporalOptions(OptionsRecord):
    """The options of the temporal planner; see :mod:`sparsescan.sampling.temporal`."""

    ratio: float = option(**RATIO)
    floor_share: float = option(0.3, check="fraction",
                                help="Share of the budget on the uniform grid; the rest on the hardest cells.")
    hardness: str = option("error+gradient", check="choice", choices=HARDNESS,
                           help="Where the rest goes: the grid-only reconstruction's error on the prediction, "
                                "the prediction's gradient, or their sum (the default).")
    rounds: int = option(2, check="positive_int",
                         help="Parts the rest is placed in, each against the reconstruction so far "
                              "(hardness error, error+gradient).")
    borders: str = option("no-return", check="choice", choices=BORDERS,
                          help="A predicted no-return beside a predicted return in its row: never planned "
                               "(no-return), or planned as a return at its neighbour's depth (undecided).")

    def check(self) -> None:
        # A round is a reconstruction, by the sender and by every receiver: a frame's header may
        # not ask for an unbounded number of them.
        super().check()
        if self.rounds > MAX_ROUNDS:
            raise ValueError(f"rounds must be an integer in [1, {MAX_ROUNDS}]; got {self.rounds!r}")


def budget_count(ratio: float, size: int) -> int:
    """The samples a frame of ``size`` cells spends at ``ratio``: ``floor(ratio * size + 1/2)``."""
    return int(min(size, math.floor(ratio * size + 0.5)))


def bilinear_from_grid(values: NDArray[np.float64], rows: NDArray[np.int64],
                       cols: NDArray[np.int64]) -> NDArray[np.float64]:
    """``values`` (H, W) rebuilt from its grid cells ``rows x cols`` alone, bilinearly (flat
    beyond the outer grid lines): what a reconstruction from the grid would give."""
    height, width = values.shape
    return _weights(height, rows) @ values[np.ix_(rows, cols)] @ _weights(width, cols).T


def _weights(length: int, positions: NDArray[np.int64]) -> NDArray[np.float64]:
    """(length, len(positions)) linear-interpolation weights of every pixel from the positions."""
    weights = np.zeros((length, positions.size))
    if positions.size == 1:
        weights[:, 0] = 1.0
        return weights
    x = np.clip(np.arange(length, dtype=np.float64), positions[0], positions[-1])
    upper = np.clip(np.searchsorted(positions, x, side="right"), 1, positions.size - 1)
    lower = upper - 1
    share = (x - positions[lower]) / (positions[upper] - positions[lower])
    weights[np.arange(length), lower] = 1.0 - share
    weights[np.arange(length), upper] += share
    return weights


def hardness_map(prediction: Prediction, rows: NDArray[np.int64], cols: NDArray[np.int64], chosen: NDArray[np.int64],
                 *, measure: str, scale: float) -> NDArray[np.float64]:
    """How hard each cell is by ``measure`` (module docstring), from the prediction alone;
    ``scale`` (metres) is the frame's normalisation (its ``unit_scale``), ``rows x cols`` the floor
    grid, ``chosen`` the cells planned so far (sorted; the grid's at first)."""
    returns = prediction.returns
    if not returns.any():
        return np.zeros(returns.shape)
    if measure == "error+gradient":
        return (hardness_map(prediction, rows, cols, chosen, measure="error", scale=scale)
                + hardness_map(prediction, rows, cols, chosen, measure="gradient", scale=scale))
    if measure == "error":
        values = prediction.range_m.ravel()[chosen] / scale  # NaN: a no-return, left out as the sensor's
        estimate, _ = biharmonic(Acquisition(shape=returns.shape, indices=chosen, values=values, stages=(),
                                             sampler="prediction", ratio_target=chosen.size / returns.size))
        error = np.nan_to_num(prediction.range_m / scale, copy=False)  # in place: a megabyte less at 128 x 1024
        error -= estimate
        return np.abs(error, out=error)
    # A no-return carries no depth: the reconstruction spans it from the returns beside it.
    predicted = fill_from_nearest(prediction.range_m, returns) / scale
    if measure == "bilinear-error":
        return np.abs(predicted - bilinear_from_grid(predicted, rows, cols))
    down, across = np.gradient(predicted)
    return np.hypot(down, across)


def plan_cells(prediction: Prediction, shape: tuple[int, int], ratio: float, *, floor_share: float,
               hardness: str, scale: float, rounds: int = 1,
               borders: str = "no-return") -> tuple[NDArray[np.int64], int]:
    """The planned cells in raster order (flat indices) and how many of them are the grid's.

    Deterministic: the same prediction gives the same plan (ties between equally hard cells go to
    the lower index), so a receiver that holds the prediction (and runs the same reconstruction
    engine) rebuilds it. ``rounds`` applies to hardness "error" and "error+gradient" (the others
    place the rest at once);
    ``borders`` is one of :data:`BORDERS` (module docstring).
    """
    size = shape[0] * shape[1]
    total = budget_count(ratio, size)
    rows, cols, grid = grid_pattern(shape, floor_share * ratio)
    if grid.size >= total:
        return np.asarray(grid[:total], dtype=np.int64), int(min(grid.size, total))
    if borders == "undecided":
        prediction = undecided_as_returns(prediction)
    returns = prediction.returns.ravel()
    chosen = np.asarray(grid, dtype=np.int64)
    left = total - grid.size
    rounds = rounds if hardness in ("error", "error+gradient") else 1
    # The prediction's gradient does not change between rounds: computed once (the same sum as
    # hardness_map's "error+gradient", in the same order, so the same bits).
    gradient = (hardness_map(prediction, rows, cols, chosen, measure="gradient", scale=scale)
                if hardness == "error+gradient" else None)
    for part in range(rounds):
        wanted = left // (rounds - part)
        left -= wanted
        if gradient is None:
            key = hardness_map(prediction, rows, cols, chosen, measure=hardness, scale=scale).ravel()
        else:
            key = hardness_map(prediction, rows, cols, chosen, measure="error", scale=scale).ravel()
            key += gradient.ravel()
        # Order: predicted returns first, hardest first; then the predicted no-returns; never a chosen cell.
        key[~returns] = -1.0
        key[chosen] = -np.inf
        chosen = np.concatenate([chosen, _largest(key, wanted)])
        chosen.sort()
    return chosen, int(grid.size)


def undecided_as_returns(prediction: Prediction) -> Prediction:
    """The prediction with every no-return cell beside a predicted return in its row taken for a
    return at its row neighbour's depth (``fill_from_nearest``): where a no-return region ends
    moves with every error of the warp (and a beam's returns come and go at a far surface), so
    such a cell is undecided, not predicted to give no return. Only the interior of a predicted
    no-return region is never planned. The planner's ``borders="undecided"``; README, "Sequences",
    measures it against the default."""
    returns = prediction.returns
    beside = np.zeros_like(returns)
    beside[:, 1:] |= returns[:, :-1]
    beside[:, :-1] |= returns[:, 1:]
    undecided = beside & ~returns
    if not undecided.any():
        return prediction
    widened = np.where(returns | undecided, fill_from_nearest(prediction.range_m, returns), np.nan)
    return Prediction(range_m=widened, landed=prediction.landed)


def _largest(key: NDArray[np.float64], wanted: int) -> NDArray[np.int64]:
    """The ``wanted`` largest keys' indices, ties to the lower index (argpartition alone leaves
    ties to its pivoting, which a receiver need not share)."""
    if wanted <= 0:
        return np.zeros(0, dtype=np.int64)
    threshold = np.partition(key, key.size - wanted)[key.size - wanted]
    above = np.flatnonzero(key > threshold)
    tied = np.flatnonzero(key == threshold)[:wanted - above.size]
    return np.concatenate([above, tied]).astype(np.int64, copy=False)


def predict_for_receiver(shape: tuple[int, int], params: Mapping[str, Any], *, previous: PreviousFrame,
                         pose: ArrayLike | None, timestamp: float | None) -> Prediction:
    """The sender's prediction, made again by a receiver from its previous decoded frame and the
    pose; a frame planned by other rules (``params["plan_version"]``, :data:`PLAN_VERSION`), a
    receiver whose previous frame is not the sender's (``params["previous_crc"]``) or that has
    nothing to bring forward is refused (ValueError saying which)."""
    if not isinstance(previous, PreviousFrame):
        raise TypeError(f"previous must be a PreviousFrame; got {type(previous).__name__}")
    if params.get("plan_version") != PLAN_VERSION:
        raise ValueError(f"the frame was planned by the temporal planner's rules version "
                         f"{params.get('plan_version', 1)!r}; this receiver rebuilds version {PLAN_VERSION} only")
    if params.get("previous_crc") != previous.checksum():
        raise ValueError("the previous frame held here is not the one the sender planned from "
                         f"(reconstruction CRC-32 {previous.checksum():08x}, the frame says "
                         f"{params.get('previous_crc')!r})")
    prediction, reason = predict_from_previous(previous, shape=shape, pose_now=pose, timestamp_now=timestamp)
    if prediction is None:
        raise ValueError(f"nothing to bring forward ({reason}): the sender would have sent a k-NN frame")
    return prediction


def replan_temporal(shape: tuple[int, int], params: Mapping[str, Any], *, previous: PreviousFrame,
                    pose: ArrayLike | None = None, timestamp: float | None = None) -> NDArray[np.int64]:
    """The temporal planner's plan rebuilt by a receiver (the registry entry's ``replan``).

    Parameters
    ----------
    shape
        The frame's (H, W).
    params
        The frame's stored params (ratio, floor_share, hardness, rounds, borders, previous_crc,
        plan_version).
    previous
        The receiver's previous decoded frame.
    pose, timestamp
        The current frame's pose and time.

    Returns
    -------
    numpy.ndarray
        The planned cells in raster order, the sender's exactly.

    Raises
    ------
    ValueError
        Params the planner does not take, another previous frame, or nothing to bring forward.
    """
    options = TemporalOptions.from_options({key: params[key] for key in ("ratio", "floor_share", "hardness", "rounds", "borders")
                                            if key in params}, owner="a temporal frame's params")
    prediction = predict_for_receiver(shape, params, previous=previous, pose=pose, timestamp=timestamp)
    cells, _ = plan_cells(prediction, shape, options.ratio, floor_share=options.floor_share,
                          hardness=options.hardness, scale=previous.unit_scale, rounds=options.rounds,
                          borders=options.borders)
    return cells


def predict_or_fall_back(lidar: SimulatedLidar, previous: PreviousFrame | None, ratio: float,
                         rng: RngLike) -> tuple[Prediction | None, SamplerResult | None]:
    """What every temporal sampler starts with: ``(prediction, None)`` from the previous frame,
    or, with nothing to bring forward, ``(None, result)``: the k-NN sampler's frame at ``ratio``
    (its defaults otherwise), its S_eta as the pattern code and its options in ``params`` (a
    receiver rebuilds it as a k-NN frame), ``params["fallback"]`` and ``info["fallback"]`` naming
    the reason. The sensor's clock starts here: the plan is the sweep's t_pos."""
    lidar.reset_clock()
    prediction, reason = predict_from_previous(previous, shape=lidar.shape, pose_now=lidar.pose,
                                               timestamp_now=lidar.timestamp)
    if prediction is not None:
        return prediction, None
    record = KnnOptions.from_options({"ratio": ratio}, owner="a temporal sampler's k-NN fallback")
    result = knn_sampler.function(lidar, record, rng)
    return None, SamplerResult(result.ratio_target, pattern_code=result.pattern_code,
                               params={**record.stored(), **result.params, "fallback": reason},
                               info={**result.info, "fallback": reason})


@declares("temporal", TemporalOptions, pattern_kind="predicted", memory_model="temporal", randomised=True,
          uses_previous=True, replan=replan_temporal, label="Temporal planner",
          help="One sweep: a floor grid plus the cells the previous frame, brought forward, marks hardest.")
def temporal_sampler(lidar: SimulatedLidar, options: TemporalOptions, rng: RngLike,
                     previous: PreviousFrame | None = None) -> SamplerResult:
    """The temporal planner (module docstring): one sweep of exactly ``floor(xi N + 1/2)``
    samples, or the k-NN sampler's frame where there is nothing to bring forward
    (``info["fallback"]`` names the reason). ``lidar``'s ``pose`` and ``timestamp`` (the IMU's and
    the clock's) give the ego-motion; ``rng`` is the fallback's randomness (the plan draws nothing)."""
    prediction, fallback = predict_or_fall_back(lidar, previous, options.ratio, rng)
    if prediction is None or previous is None:
        assert fallback is not None
        return fallback
    cells, grid_count = plan_cells(prediction, lidar.shape, options.ratio, floor_share=options.floor_share,
                                   hardness=options.hardness, scale=previous.unit_scale, rounds=options.rounds,
                                   borders=options.borders)
    lidar.measure(cells, stage="sweep")
    return SamplerResult(options.ratio, params={"previous_crc": previous.checksum(), "plan_version": PLAN_VERSION},
                         info={"fallback": None, "grid_samples": grid_count,
                               "planned_samples": int(cells.size - grid_count),
                               "predicted_returns": float(prediction.returns.mean())})


__all__ = ["BORDERS", "HARDNESS", "MAX_ROUNDS", "PLAN_VERSION", "TemporalOptions", "bilinear_from_grid",
           "budget_count", "hardness_map", "plan_cells", "predict_for_receiver", "predict_or_fall_back",
           "replan_temporal", "temporal_sampler", "undecided_as_returns"]
