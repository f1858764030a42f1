"""Real-time reconstruction: the smoothest surface (in second differences) through the samples.

    minimise  sum over pixels of w (L z)^2   subject to   z_i = y_i  at every returned sample i

where L is the 5-point graph Laplacian of the pixel grid with free (Neumann) borders and w is 1
except at samples next to a depth jump (see :func:`curvature_weights`). With w = 1 the
minimiser is the discrete thin-plate / biharmonic interpolant: it reproduces planes exactly (so
slanted planar depth stays planar), bends smoothly between samples and, unlike piecewise-linear
interpolation, does not crease along the edges of an arbitrary triangulation.

Measured over the 27 Middlebury scenes (seed 0, the same samples for both), the mean PSNR is
above Delaunay-linear interpolation by 0.24 / 0.80 dB for the k-NN sampler at xi = 0.1 / 0.2,
0.16 / 0.20 dB for the grid and 0.38 / 0.40 dB for random samples
(``benchmarks/bench_realtime.py --psnr-all``). Edge-hugging patterns are the exception: on the
oracle sampler's (samples crowded along depth edges, large unmeasured planar regions) the
second-order energy extrapolates the slopes at the edges into the holes and loses 12-14 dB to
linear. Such a pattern is detected (:func:`has_sparse_regions`: a 24 x 24 tile holding under a
quarter of the mean tile's samples; no grid, k-NN or random pattern of the 27 scenes at xi = 0.1
or 0.2 has one) and gets the harmonic (first-order) interpolant instead, which has no slope to
carry (``holes="auto"``, the default), solved to convergence by conjugate gradient with a
multigrid preconditioner (:mod:`sparsescan.reconstruct.multigrid`; a fixed number of cascade
steps stops short across wide holes, 11 dB below linear on Monopoly): +0.23 / +0.94 dB over
linear on the oracle's patterns at xi = 0.1 / 0.2 (27 of 27 scenes detected; the worst scene,
Laundry: -2.0 / -0.2 dB; an empty 16 x 16 tile, the test before, missed Cloth1 and Cloth2 and
gave +0.07 / +0.79 dB, worst -2.9), at 20-28 ms a frame in the Rust kernel (native/kernel/src/multigrid.rs,
``engine="native"``) against 124-217 ms in numpy (5.5-10x), instead of the cascade's 8-9 ms
(oracle patterns of Art, Monopoly and Moebius at xi = 0.1 / 0.2, CPU medians of 3 on one core
after a warm-up run, two runs; the PSNR within 0.01 dB of numpy's:
``python benchmarks/bench_harmonic.py``).

Why this solver: no triangulation is built (a Delaunay of 10^4 samples alone costs more than a
33 ms frame), the work is O(pixels) per pass for any sample pattern, and nothing is cached
between calls, so every frame pays the same. It is a cascade (coarse-to-fine) of conjugate
gradient solves:

1. a pyramid of 2x2 block sums of the sample values and of the sample counts, down to at most
   ``_COARSEST`` pixels a side; at each level a pixel is constrained to the mean of the samples
   it covers (at 10 % sampling every 8x8 block holds a sample, so the coarse levels are exactly
   determined and cost almost nothing);
2. from the coarsest level up, the previous level's solution is repeated 2x2 as the starting
   point and ``iterations`` conjugate-gradient steps are taken on the level's problem (the energy
   above restricted to the unconstrained pixels: symmetric positive definite there, so CG applies).

The coarse level supplies the long wavelengths that CG at the fine level would need many steps
for; the fine steps only fix what the 2x2 repetition got wrong near the samples. With 10 steps
per level the PSNR is within about 0.05 dB of the exact minimiser (Art and Moebius, k-NN, grid
and random patterns, against the sparse-LU solution; tests/test_biharmonic.py has the
convergence test).

The same cascade runs in the Rust kernel (native/kernel/src/biharmonic.rs, ``engine="native"``,
the default when built: about 9 ms at 463x370 on one core against about 20 ms here); this module
is its reference, and the two agree to float32 rounding.

The iteration runs in float32 (memory-bound, and single precision is far below any depth map's
accuracy); the returned map is float64 with the samples put back bit for bit. No-return samples
(NaN) carry no depth and are left out.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_positive_int, check_positive_real
from ..limits import MAX_SOLVER_ITERATIONS
from ..acquisition import Acquisition
from ..engine import ENGINES, native_function, resolve_engine
from ..options import OptionsRecord, option
from .interpolate import returned_samples
from .multigrid import block_sums, harmonic_fill, repeated_blocks
from .reconstructor import Reconstructor
from .result import ReconstructionInfo

# The Rust kernel's fills; None without the kernel (the numpy reference below runs).
_native_fill = native_function("biharmonic_fill")
_native_harmonic = native_function("harmonic_fill")

# The engines (sparsescan/engine.py): "native", the Rust kernel (native/kernel/src/biharmonic.rs,
# and multigrid.rs for the hole fill); "numpy", this module's reference.

#: Conjugate-gradient steps per pyramid level (see the module docstring for why 10).
DEFAULT_ITERATIONS = 10
#: The depth jump between adjacent samples (on the [0, 1] scale) at which a sample's curvature
#: counts half (see :func:`curvature_weights`).
DEFAULT_EDGE = 0.01
#: Coarsen until both sides are at most this many pixels.
_COARSEST = 8
#: Sparse-region detection (see :func:`has_sparse_regions`): the tile side, and the share of the
#: mean tile's sample count below which a tile is sparse.
SPARSE_BLOCK = 24
SPARSE_FRACTION = 0.25
#: The harmonic fill's relative residual at which the multigrid-preconditioned CG stops, and its
#: step limit (see :mod:`sparsescan.reconstruct.multigrid`).
HOLE_TOLERANCE = 1e-5
HOLE_MAX_STEPS = 100
#: "auto": a pattern with large holes is filled harmonically; "off": always biharmonic.
HOLE_FILLS = ("auto", "off")


def _laplacian(u: np.ndarray, out: np.ndarray) -> np.ndarray:
    """out = L u, L = Dy^T Dy + Dx^T Dx with forward differences (free borders)."""
    out.fill(0)
    dy = u[1:] - u[:-1]
    out[1:] += dy
    out[:-1] -= dy
    dx = u[:, 1:] - u[:, :-1]
    out[:, 1:] += dx
    out[:, :-1] -= dx
    return out


def _energy_gradient(u: np.ndarray, weights: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """second = L W L u: the gradient of sum w (L u)^2 / 2 (L is symmetric)."""
    _laplacian(u, first)
    first *= weights
    return _laplacian(first, second)


def conjugate_gradient(z: np.ndarray, free: np.ndarray, iterations: int,
                       weights: np.ndarray | None = None, *, order: int = 2) -> tuple[np.ndarray, float]:
    """``iterations`` CG steps on sum w (L z)^2 (``order`` 2) or on z^T L z = sum |grad z|^2
    (``order`` 1, harmonic; ``weights`` unused) over the pixels where ``free`` is 1, in place.

    ``z`` holds the constraints where ``free`` is 0; those pixels are never changed. ``weights``
    (default 1) must be positive wherever ``free`` is 1. Returns z and the norm of the final
    residual (the energy's gradient on the free pixels).
    """
    if weights is None:
        weights = np.ones_like(z)
    first, second = np.empty_like(z), np.empty_like(z)

    def gradient(u: np.ndarray) -> np.ndarray:
        if order == 1:
            return _laplacian(u, second)
        return _energy_gradient(u, weights, first, second)

    residual = -gradient(z) * free
    direction = residual.copy()
    rr = float(np.vdot(residual, residual))
    for _ in range(iterations):
        if rr == 0.0:
            break
        product = gradient(direction)
        product *= free
        curvature = float(np.vdot(direction, product))
        if curvature <= 0.0:  # the direction lies in the kernel: nothing left to minimise
            break
        step = rr / curvature
        z += step * direction
        residual -= step * product
        rr_next = float(np.vdot(residual, residual))
        direction *= rr_next / rr
        direction += residual
        rr = rr_next
    return z, rr ** 0.5


def _coarsen(sums: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """2x2 block sums (odd sides padded with an empty row/column)."""
    height, width = sums.shape
    coarse_shape = ((height + 1) // 2, (width + 1) // 2)
    return block_sums(sums, coarse_shape), block_sums(counts, coarse_shape)


def curvature_weights(values: np.ndarray, constrained: np.ndarray, edge: float) -> np.ndarray:
    """1 on free pixels; on a constrained pixel 1 / (1 + (jump / edge)^2), where ``jump`` is the
    largest depth difference to a constrained 4-neighbour.

    The curvature at a sample is what carries a slope across it; next to a depth edge between
    adjacent samples that slope is the edge's, and extrapolated into a hole it overshoots by the
    edge height (an edge-hugging pattern such as the oracle's loses 20 dB to linear that way).
    Down-weighting the curvature there lets the surface bend freely at the sample, as
    harmonic interpolation would, and keeps the second-order behaviour on smooth samples.
    """
    jump = np.zeros(values.shape, values.dtype)
    for axis in (0, 1):
        whole = slice(None)
        lead = (slice(1, None), whole) if axis == 0 else (whole, slice(1, None))
        trail = (slice(None, -1), whole) if axis == 0 else (whole, slice(None, -1))
        both = constrained[lead] & constrained[trail]
        step = np.where(both, np.abs(values[lead] - values[trail]), 0)
        np.maximum(jump[lead], step, out=jump[lead])
        np.maximum(jump[trail], step, out=jump[trail])
    weights = 1 / (1 + (jump / edge) ** 2)
    weights[~constrained] = 1
    return weights.astype(values.dtype, copy=False)


def biharmonic_fill(shape: tuple[int, int], indices: np.ndarray, values: np.ndarray, *,
                    iterations: int = DEFAULT_ITERATIONS, edge: float | None = DEFAULT_EDGE,
                    dtype=np.float32, order: int = 2) -> tuple[np.ndarray, dict]:
    """The dense (H, W) map through ``values`` at the distinct flat ``indices`` (no validation).

    ``order`` 1 runs the same cascade on the harmonic (first-order) energy instead (``edge``
    unused). Returns the float64 map and diagnostics (``levels``, ``residual``: the final
    fine-level residual norm).
    """
    height, width = shape
    sums = np.zeros(height * width, dtype)
    counts = np.zeros(height * width, dtype)
    sums[indices] = values
    counts[indices] = 1
    pyramid = [(sums.reshape(shape), counts.reshape(shape))]
    while max(pyramid[-1][0].shape) > _COARSEST:
        pyramid.append(_coarsen(*pyramid[-1]))
    estimate = None
    residual = 0.0
    for level_sums, level_counts in reversed(pyramid):
        constrained = level_counts > 0
        means = level_sums[constrained] / level_counts[constrained]
        if estimate is None:
            estimate = np.full(level_sums.shape, means.mean(), dtype)
        else:
            estimate = repeated_blocks(estimate, level_sums.shape).astype(dtype, copy=True)
        estimate[constrained] = means
        weights = None if edge is None or order == 1 else curvature_weights(estimate, constrained, edge)
        estimate, residual = conjugate_gradient(estimate, (~constrained).astype(dtype), iterations, weights,
                                                order=order)
    assert estimate is not None  # the pyramid has at least the image itself
    dense = estimate.astype(np.float64)
    # The samples are exact measurements; put them back bit for bit (float32 rounded them).
    dense.ravel()[indices] = values
    return dense, {"levels": len(pyramid), "residual": residual}


def _harmonic_fill(shape: tuple[int, int], indices: np.ndarray, values: np.ndarray, iterations: int,
                   engine: str, tolerance: float = HOLE_TOLERANCE) -> tuple[np.ndarray, dict, str]:
    """The harmonic interpolant, to ``tolerance``, by the multigrid-preconditioned CG, which
    converges at a rate that no hole's width slows. Returns the map, diagnostics and the engine
    that ran.

    Native (when the extension has it): started from the mean of the samples. The cascade's
    first-order fill as the start saves 2-6 CG steps but costs more than they do (~14 ms in
    numpy against ~1.5 ms a step): oracle patterns of Art, Monopoly, Moebius at xi = 0.1 / 0.2,
    11 / 9, 11 / 8, 12 / 9 steps in 23 / 20, 22 / 19, 27 / 23 ms from the mean against 8 / 6,
    8 / 6, 6 / 4 steps in 34 / 33, 32 / 33, 31 / 31 ms from the cascade, the PSNR within 0.01 dB
    (``python benchmarks/bench_harmonic.py --starts --repeat 5``, CPU medians on one core). The
    numpy reference keeps the cascade's start: there a CG step (~25 ms) costs more than the cascade.
    The native diagnostics have no ``levels``: no cascade ran."""
    if engine == "native" and _native_harmonic is not None:
        dense, steps, relative = _native_harmonic(indices, values, shape, tolerance=tolerance,
                                                  max_iterations=HOLE_MAX_STEPS)
        return dense, {"residual": relative, "multigrid_steps": steps}, "native"
    first, cascade = biharmonic_fill(shape, indices, values, iterations=iterations, order=1)
    constrained = np.zeros(shape[0] * shape[1], dtype=bool)
    constrained[indices] = True
    known = np.zeros(shape[0] * shape[1])
    known[indices] = values
    dense, steps, relative = harmonic_fill(known.reshape(shape), constrained.reshape(shape),
                                           tolerance=tolerance, max_iterations=HOLE_MAX_STEPS,
                                           start=first)
    # The samples are exact measurements: bit for bit.
    dense.ravel()[indices] = values
    return dense, {"levels": cascade["levels"], "residual": relative, "multigrid_steps": steps}, "numpy"


def sparse_tile_share(shape: tuple[int, int], indices: np.ndarray, *, block: int = SPARSE_BLOCK,
                      fraction: float = SPARSE_FRACTION) -> float:
    """The share of the image's tiles, about ``block`` x ``block`` pixels each (the image cut into
    ``H // block`` x ``W // block`` equal tiles, so no thin tile at a border), holding fewer than
    ``fraction`` of the mean tile's count of ``indices`` (an empty tile among them)."""
    height, width = shape
    tile_rows, tile_cols = max(height // block, 1), max(width // block, 1)
    tile = (indices // width) * tile_rows // height * tile_cols + (indices % width) * tile_cols // width
    counts = np.bincount(tile, minlength=tile_rows * tile_cols)
    return float(np.count_nonzero(counts < fraction * counts.mean())) / counts.size


def has_sparse_regions(shape: tuple[int, int], indices: np.ndarray) -> bool:
    """Whether any tile is sparse (:func:`sparse_tile_share`): the sign of an edge-hugging pattern
    such as the oracle's, whose samples crowd along depth edges and leave planar regions with few
    or none. Over the 27 Middlebury scenes (seed 0, no-returns counted as measured) no grid or
    k-NN pattern at xi = 0.02, 0.05, 0.1 or 0.2 and no random one at 0.05, 0.1 or 0.2 has a
    sparse 24 x 24 tile, while every oracle pattern has, with 0.35 % to 61 % of its tiles sparse;
    random patterns at xi = 0.02 (11.5 samples in a tile on average) have up to 0.74 %, in 2 of
    the 27 scenes. An empty 16 x 16 tile, the test before, missed the oracle's patterns of Cloth1
    and Cloth2 (-2.9 dB against linear on Cloth2 at xi = 0.1)."""
    return sparse_tile_share(shape, indices) > 0.0


@dataclass(frozen=True)
class BiharmonicOptions(OptionsRecord):
    """The options of :func:`biharmonic` (``"biharmonic"``): its signature's defaults are these."""

    iterations: int = option(DEFAULT_ITERATIONS, check="positive_int", maximum=MAX_SOLVER_ITERATIONS,
                             cli="--biharmonic-iterations",  # --iterations is the samplers'
                             help="Conjugate-gradient steps per pyramid level.")
    edge: float | None = option(DEFAULT_EDGE, check="positive", optional=True,
                                help="Depth jump (0-1 scale) at which a sample's curvature weight halves "
                                     "(None: every sample weighs 1).")
    engine: str | None = option(None, check="choice", choices=ENGINES, optional=True,
                                cli="--biharmonic-engine",  # --engine is the samplers'
                                help="Rust kernel or numpy reference (default: native when built).")
    holes: str = option("auto", check="choice", choices=HOLE_FILLS,
                        help="auto: a pattern with large empty regions (edge-hugging, the oracle's) "
                             "is filled harmonically; off: always biharmonic.")
    hole_tolerance: float = option(HOLE_TOLERANCE, check="fraction",
                                   help="Relative residual at which the harmonic hole fill stops.")


def biharmonic(acquisition: Acquisition, *, callback=None, iterations: int = BiharmonicOptions.iterations,
               edge: float | None = BiharmonicOptions.edge, engine: str | None = BiharmonicOptions.engine,
               holes: str = BiharmonicOptions.holes,
               hole_tolerance: float = BiharmonicOptions.hole_tolerance) -> tuple[np.ndarray, ReconstructionInfo]:
    """The smoothest surface through the samples (discrete biharmonic), by a coarse-to-fine CG.

    Parameters
    ----------
    acquisition: the samples; NaN values (no return) are left out.
    callback: ``callback(1, z, record)`` once, at the end.
    iterations: conjugate-gradient steps per pyramid level (>= 1); more is closer to the exact
        minimiser and slower (about 0.5 ms per step at 463x370 on one core).
    edge: the depth jump between adjacent samples (> 0, [0, 1] scale) at which a sample's
        curvature weight is 1/2 (see :func:`curvature_weights`); None weighs every sample 1
        (the plain biharmonic interpolant).
    engine: "native" (the Rust kernel, default when built) or "numpy" (the reference); they agree
        to float32 rounding.
    holes: "auto" (default): a pattern with sparse regions (:func:`has_sparse_regions`, e.g.
        the oracle's samples crowded on depth edges) gets the harmonic (first-order) interpolant
        instead: multigrid-preconditioned CG to a relative residual of ``HOLE_TOLERANCE``, in
        the Rust kernel (from the mean of the samples) when ``engine`` is "native" and the
        extension has it, else in numpy (from the cascade's first-order fill with
        ``iterations`` steps per level); the info's ``engine`` says which ran. A second-order
        energy carries the slopes at the edges deep into such holes. "off": always biharmonic.
    hole_tolerance: the relative residual, in (0, 1), at which that harmonic fill stops
        (``HOLE_TOLERANCE`` by default; a start for an iterative method needs less, see
        :mod:`.l1_tv2`).
    """
    iterations = check_positive_int(iterations, name="iterations", maximum=MAX_SOLVER_ITERATIONS)
    if edge is not None:
        edge = check_positive_real(edge, name="edge")
    engine = resolve_engine(engine)
    check_choice(holes, name="holes", choices=HOLE_FILLS)
    hole_tolerance = check_positive_real(hole_tolerance, name="hole_tolerance")
    if hole_tolerance >= 1.0:
        raise ValueError(f"hole_tolerance must be in (0, 1); got {hole_tolerance!r}")
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    start = time.perf_counter()
    indices, values = returned_samples(acquisition)
    # Every measured position counts, no-returns included: a region the sensor saw but got no
    # echo from has no truth to score either, so it is not a hole to fill well.
    harmonic = holes == "auto" and has_sparse_regions(acquisition.shape, acquisition.indices)
    ran = engine
    if harmonic:
        dense, diagnostics, ran = _harmonic_fill(acquisition.shape, indices, values, iterations, engine,
                                                 hole_tolerance)
    elif engine == "native":
        assert _native_fill is not None  # resolve_engine gives "native" only when the kernel is built
        dense, levels, residual = _native_fill(indices, values, acquisition.shape, iterations=iterations, edge=edge)
        diagnostics = {"levels": levels, "residual": residual}
    else:
        dense, diagnostics = biharmonic_fill(acquisition.shape, indices, values, iterations=iterations, edge=edge)
    wall = time.perf_counter() - start
    if callback is not None:
        callback(1, dense, {"iteration": 1, "objective": None, "wall_s": wall})
    info = ReconstructionInfo(
        method="biharmonic", iterations=iterations, objective=None, wall_s=wall, converged=True,
        options={"iterations": iterations, "edge": edge, "engine": ran,
                 "holes": holes, "hole_tolerance": hole_tolerance, "fill": "harmonic" if harmonic else "biharmonic",
                 "samples_used": int(indices.size), **diagnostics},
    )
    return dense, info


BIHARMONIC = Reconstructor("biharmonic", biharmonic, BiharmonicOptions,
                           "Real-time: smoothest (biharmonic) surface through the samples, coarse-to-fine CG.")
