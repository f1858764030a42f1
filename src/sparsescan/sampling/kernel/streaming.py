"""Streaming single-pass refinement (beyond the paper; docs/kernel.md §7); mirrors streaming.rs.

Pilot row r's representatives are drawn, and their k-NN neighbours emitted, as soon as pilot row
r + 1 is in (its central differences need it). tau cannot be solved on a gradient not yet seen,
so it is either carried from the previous frame (``tau=...``) or a running estimate, updated once
per pilot row from the mean gradient seen so far and the budget still unspent:

    tau_r = (K - E_<r) / (mean(a over rows 0..r) * (M - r nw))

(0 once the budget is spent), the unsaturated root of eq. 8 for the rest of the frame. The draw
of pixel j uses the same SplitMix64 stream position as the two-pass sampler and the expansion
rule is the same, so with the same tau both give the same pattern.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validate import check_choice, check_positive_int
from ...deprecation import renamed_keyword
from ...engine import native_kernel, resolve_engine
from .draw import splitmix64_uniform
from .expand import NEIGHBOURHOODS, expand_representatives
from .gradient import gradient_magnitude


def check_tau(tau: object) -> float | None:
    """A carried tau (a finite real >= 0), or None for the running estimate."""
    if tau is None:
        return None
    if isinstance(tau, bool) or not isinstance(tau, (int, float, np.floating, np.integer)):
        raise TypeError(f"tau must be a real number >= 0 or None; got {tau!r}")
    value = float(tau)
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"tau must be a finite number >= 0 or None (running estimate); got {value!r}")
    return value


def _sequential_sum(start: float, values: np.ndarray) -> float:
    # A left-to-right accumulation, the order the kernel uses (np.sum would round differently).
    return float(np.cumsum(np.concatenate(([start], values)))[-1])


def row_taus(a: np.typing.NDArray[np.float64], count: int, tau: float | None) -> tuple[np.typing.NDArray[np.float64], np.typing.NDArray[np.float64]]:
    """tau for each pilot row and the probabilities p (nh, nw) the streaming sampler uses."""
    nh, nw = a.shape
    m = nh * nw
    taus = np.empty(nh)
    p = np.empty_like(a)
    seen_sum = 0.0
    expected = 0.0
    for r in range(nh):
        if tau is None:
            seen_sum = _sequential_sum(seen_sum, a[r])
            left = count - expected
            mean = seen_sum / ((r + 1) * nw)
            taus[r] = 0.0 if (left <= 0.0 or mean <= 0.0) else left / (mean * (m - r * nw))
        else:
            taus[r] = tau
        # p = 0 on flat pixels, also when tau overflowed to +inf (0 * inf would be NaN).
        with np.errstate(invalid="ignore", over="ignore"):
            p[r] = np.where(a[r] > 0, np.minimum(taus[r] * a[r], 1.0), 0.0)
        expected = _sequential_sum(expected, p[r])
    return taus, p


def stream_refine(x1: np.typing.ArrayLike, rows: np.typing.ArrayLike, cols: np.typing.ArrayLike, height: int, width: int, *,
                  count: int, neighbourhood: str | None = None, seed: int = 0, tau: float | None = None,
                  engine: str | None = None,
                  shape: str | None = None) -> tuple[np.typing.NDArray[np.bool_], np.typing.NDArray[np.int64], float]:
    """The streaming refinement of the pilot image ``x1`` (nh, nw) (``shape`` is the deprecated
    name of ``neighbourhood``, default "square").

    Returns (S_eta as bool (nh*nw,), S2 flat indices in emission order, tau of the last row, to
    carry to the next frame).
    """
    neighbourhood = renamed_keyword(neighbourhood, shape, old_name="shape", default="square")
    check_choice(neighbourhood, name="neighbourhood", choices=NEIGHBOURHOODS)
    tau = check_tau(tau)
    x1 = np.asarray(x1, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    if x1.shape != (rows.size, cols.size):
        raise ValueError(f"x1 must have shape (len(rows), len(cols)) = ({rows.size}, {cols.size}); got {x1.shape}")
    count = check_positive_int(count, name="count", minimum=0)
    if count > x1.size:
        raise ValueError(f"count must be at most the number of pilot pixels ({x1.size}); got {count}")
    if resolve_engine(engine) == "native":
        selected, s2, last_tau = native_kernel().stream_refine(
            np.ascontiguousarray(x1), rows, cols, height, width, count=count, neighbourhood=neighbourhood, seed=seed,
            tau=tau)
        return selected, s2, last_tau
    if rows.size < 2 or cols.size < 2:
        raise ValueError("the pilot grid needs at least 2 positions on each axis")
    with np.errstate(over="ignore", invalid="ignore"):
        a = gradient_magnitude(x1)
    if not np.all(np.isfinite(a)):
        raise ValueError("the pilot values are so large that their gradient is not finite")
    taus, p = row_taus(a, count, tau)
    selected = (splitmix64_uniform(seed, a.size) < p.ravel())
    s2 = expand_representatives(selected, rows, cols, neighbourhood, (height, width))
    return selected, s2, float(taus[-1])
