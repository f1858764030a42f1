"""The driver of the ADMM reconstructions: sparsity terms, the multiscale form, the result.

:func:`run` turns an acquisition and checked options (from :mod:`sparsescan.reconstruct.admm`)
into ``(depth, info)``: it builds the sparsity terms (transforms cached per shape), starts from
the samples, a given ``initial`` or the ``biharmonic`` fill (``warm_start``), solves at 1/4, 1/2
and full size when ``multiscale`` (each scale warm-started by the upsampled previous one, with
its samples coarsened), and scores the clipped result on the true objective.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ..acquisition import Acquisition
from ..operators.restriction import Restriction
from ..operators.wavelet import Wavelet2D
from .admm_solver import ADMMSolver, SparsityTerm, objective
from .biharmonic import biharmonic
from .interpolate import returned_samples
from .result import Callback, ReconstructionInfo

if TYPE_CHECKING:
    from ..operators.contourlet import ContourletSD

__all__ = ["run", "sparsity_terms", "sample_images", "coarsen", "upsample", "MULTISCALE_FACTORS",
           "MIN_COARSE_SIDE"]

#: Scales of the multiscale form, coarsest first ([13]: 1/4, 1/2, 1).
MULTISCALE_FACTORS = (4, 2, 1)

#: A coarse level whose shorter side would fall below this many pixels is skipped: it carries too
#: few samples to be worth warm-starting from, and the contourlet's pyramid needs room.
MIN_COARSE_SIDE = 32


@functools.lru_cache(maxsize=16)
def _wavelet(shape: tuple[int, int], wavelet: str, levels: int) -> Wavelet2D:
    return Wavelet2D(shape, wavelet=wavelet, levels=levels)


@functools.lru_cache(maxsize=16)
def _contourlet(shape: tuple[int, int], dfb_levels: tuple[int, ...], fan_filters: str) -> "ContourletSD":
    # Imported here: the contourlet is the costly part to build, and admm-wt never needs it.
    from ..operators.contourlet import ContourletSD

    return ContourletSD(shape, dfb_levels=dfb_levels, fan_filters=fan_filters)


def sparsity_terms(method: str, shape: tuple[int, int], options: Mapping[str, Any]) -> list[SparsityTerm]:
    """The wavelet term, and for "admm-wtct" the contourlet term, with their initial penalties."""
    wavelet = _wavelet(shape, options["wavelet"], options["wavelet_levels"])
    terms = [SparsityTerm("wavelet", wavelet, wavelet.adjoint, options["lambda1"], options["rho1"],
                          wavelet.lowpass_slice)]
    if method == "admm-wtct":
        contourlet = _contourlet(shape, options["dfb_levels"], options["fan_filters"])
        synthesis = contourlet.inverse if options["contourlet_step"] == "inverse" else contourlet.adjoint
        terms.append(SparsityTerm("contourlet", contourlet, synthesis, options["lambda2"],
                                  options["rho2"], contourlet.lowpass_slice))
    return terms




def run(method: str, acquisition: Acquisition, options: dict[str, Any], *, callback: Callback | None,
        initial: ArrayLike | None) -> tuple[NDArray[np.float64], ReconstructionInfo]:
    """Solve ``method`` ("admm-wtct" or "admm-wt") with checked ``options``; see the admm module."""
    started = time.perf_counter()
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    mask, data = sample_images(acquisition)
    shape = mask.shape
    x: NDArray[np.float64] | None = None
    if initial is not None:
        x = np.asarray(initial, dtype=np.float64)
        if x.shape != shape or not np.all(np.isfinite(x)):
            raise ValueError(f"initial must be a finite array of the acquisition's shape {shape}; "
                             f"got shape {x.shape}")

    if initial is not None and options["multiscale"]:
        raise ValueError("initial cannot be combined with multiscale=True: the multiscale form "
                         "warm-starts each scale from the coarser one")
    if options["warm_start"] == "biharmonic":
        if x is not None:
            raise ValueError("initial and warm_start='biharmonic' name two starts; give one")
        # Without its harmonic fill of sparse tiles (holes="off"): 12 instead of 89 ms CPU on a
        # 1216 x 352 KITTI frame, and the ADMM from it is lower after 16 iterations (4.045
        # against 4.061 on drive 0009 frame 8): where that fill differs, the iteration moves anyway.
        x = biharmonic(acquisition, holes="off")[0]
    factors = [f for f in MULTISCALE_FACTORS if f == 1 or min(shape) / f >= MIN_COARSE_SIDE] \
        if options["multiscale"] else [1]
    history: list[dict[str, Any]] = []
    total = 0
    converged = stopped = False
    for factor in factors:
        level_mask, level_data = coarsen(mask, data, factor, options["coarse_data"])
        if x is not None and x.shape != level_mask.shape:
            x = upsample(x, level_mask.shape)
        solver = ADMMSolver(level_mask, level_data, sparsity_terms(method, level_mask.shape, options),
                            beta=options["beta"], mu=options["mu"], gamma=options["gamma"],
                            penalty_decay=options["penalty_decay"], residual_growth=options["residual_growth"],
                            initial=x)
        converged = False
        for level_iteration in range(1, options["max_iterations"] + 1):
            record = solver.step()
            total += 1
            record.update(iteration=total, scale=1.0 / factor, scale_iteration=level_iteration)
            history.append(record)
            if callback is not None and callback(total, solver.x, record) is True:
                stopped = True
            if level_iteration > 1 and record["relative_change"] <= options["tol"]:
                converged = True
            if converged or stopped:
                break
        x = solver.x
        if stopped:
            break
    assert x is not None  # factors always holds 1: the loop above ran and set x
    if x.shape != shape:  # stopped by the callback on a coarse level
        x = upsample(x, shape)
    depth = np.clip(x, 0.0, 1.0)
    value = objective(depth, mask, data, sparsity_terms(method, shape, options), options["beta"])
    recorded = {k: v for k, v in options.items()}
    recorded["scales"] = tuple(1.0 / f for f in factors)
    info = ReconstructionInfo(method=method, iterations=total, objective=value,
                              wall_s=time.perf_counter() - started, converged=converged and not stopped,
                              options=recorded, history=tuple(history))
    return depth, info


def sample_images(acquisition: Acquisition) -> tuple[np.ndarray, np.ndarray]:
    """diag(S^T S) as a bool (H, W) mask of the returned samples, and S^T b (0 off the samples)."""
    indices, values = returned_samples(acquisition)
    sampling = Restriction(acquisition.shape, indices)
    return sampling.mask, sampling.adjoint(values)


def coarsen(mask: np.ndarray, data: np.ndarray, factor: int, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """The samples seen at 1/factor of the size (see the module docstring)."""
    if factor == 1:
        return mask, data
    height, width = mask.shape
    coarse = (math.ceil(height / factor), math.ceil(width / factor))
    if mode == "nearest":
        rows = np.minimum(np.arange(coarse[0]) * factor + factor // 2, height - 1)
        cols = np.minimum(np.arange(coarse[1]) * factor + factor // 2, width - 1)
        return mask[np.ix_(rows, cols)], np.where(mask, data, 0.0)[np.ix_(rows, cols)]
    padded_mask = np.zeros((coarse[0] * factor, coarse[1] * factor))
    padded_sum = np.zeros_like(padded_mask)
    padded_mask[:height, :width] = mask
    padded_sum[:height, :width] = np.where(mask, data, 0.0)
    counts = padded_mask.reshape(coarse[0], factor, coarse[1], factor).sum(axis=(1, 3))
    sums = padded_sum.reshape(coarse[0], factor, coarse[1], factor).sum(axis=(1, 3))
    sampled = counts > 0
    return sampled, np.divide(sums, counts, out=np.zeros_like(sums), where=sampled)


def upsample(x: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Bilinear resampling to ``shape`` with pixel centres aligned (as imresize does). The toolbox
    resizes bicubically; bilinear is exact on planes and never overshoots a depth edge, and it is
    only the warm start."""
    rows = (np.arange(shape[0]) + 0.5) * (x.shape[0] / shape[0]) - 0.5
    cols = (np.arange(shape[1]) + 0.5) * (x.shape[1] / shape[1]) - 0.5
    grid = np.meshgrid(rows, cols, indexing="ij")
    return ndimage.map_coordinates(x, grid, order=1, mode="nearest")
