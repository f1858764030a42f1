"""The fused samplers (docs/kernel.md §3); mirrors pipeline.rs.

:func:`refine_knn` is the refinement stage of the proposed sampler (Alg. 1, lines 8-10): the
gradient of the pilot image, the representatives S_eta at eta = (1 - alpha) / (k alpha)
(eq. 29) of its M_alpha pixels, and their k-NN expansion S2. :func:`oracle_select` is the oracle
[12]: the same selection on the full-resolution gradient of the ground truth.

eq. 29's feasibility rule of alpha (``check_alpha``, ``eta_for``) lives in :mod:`sparsescan.budget`,
which the samplers' records and the memory model both apply.
"""

from __future__ import annotations

import math

import numpy as np

from ...deprecation import renamed_keyword
from .draw import select_representatives
from .expand import expand_representatives
from .gradient import gradient_magnitude


def selection_count(ratio: float, size: int) -> int:
    """K = floor(ratio * size + 0.5), clipped to [0, size]."""
    return int(min(max(math.floor(ratio * size + 0.5), 0), size))


def refine_knn(x1: np.typing.ArrayLike, rows: np.typing.ArrayLike, cols: np.typing.ArrayLike, height: int, width: int, *,
               count: int, neighbourhood: str | None = None, draw: str = "random", seed: int = 0,
               solver: str = "exact", iterations: int = 64,
               shape: str | None = None) -> tuple[np.typing.NDArray[np.bool_], np.typing.NDArray[np.int64], float, int]:
    """The refinement stage of Alg. 1 on the pilot image ``x1`` (nh, nw) of the grid
    ``rows`` x ``cols`` on a ``height`` x ``width`` image (``shape`` is the deprecated name of
    ``neighbourhood``, default "square").

    Returns (S_eta bitmap as bool (nh*nw,), S2 flat indices, tau, tau iterations).
    """
    neighbourhood = renamed_keyword(neighbourhood, shape, old_name="shape", default="square")
    gradient = gradient_magnitude(x1).ravel()
    selected, tau, used = select_representatives(
        gradient, count, draw=draw, seed=seed, solver=solver, iterations=iterations)
    s2 = expand_representatives(selected, rows, cols, neighbourhood, (height, width))
    return selected, s2, tau, used


def oracle_select(depth: np.typing.ArrayLike, count: int, *, draw: str = "random", seed: int = 0, solver: str = "exact",
                  iterations: int = 64) -> tuple[np.typing.NDArray[np.bool_], float, int]:
    """The oracle [12]: ``count`` pixels chosen on the gradient of the (H, W) ``depth`` (NaN, a
    no-return, is unknown: docs/kernel.md §2). Returns (selected bool (H*W,), tau, tau iterations)."""
    gradient = gradient_magnitude(depth).ravel()
    return select_representatives(gradient, count, draw=draw, seed=seed, solver=solver, iterations=iterations)
