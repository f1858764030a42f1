"""The harmonic fill solved to convergence: conjugate gradient preconditioned by an aggregation
multigrid V-cycle.

The harmonic interpolant through samples ``y`` at the constrained pixels C minimises the sum of
squared differences between 4-neighbours, sum over edges (z_i - z_j)^2, with z_i = y_i on C. On
the free pixels F that is the linear system

    K z_F = b,   (K u)_i = d_i u_i + sum_{j ~ i, j in F} (u_i - u_j),   b_i = sum_{j ~ i, j in C} y_j

with d_i the number of constrained neighbours of i: a weighted graph Laplacian plus a diagonal,
symmetric positive definite whenever some pixel is constrained. Plain conjugate gradient needs
about as many steps as the widest unmeasured region is wide (hundreds on an edge-hugging pattern
such as the oracle's), and a fixed number of coarse-to-fine steps stops short of the solution there
(12 dB below it on Middlebury Monopoly, oracle at xi = 0.1). Preconditioned by one V-cycle, the
steps hardly depend on the size of the holes.

The hierarchy (written here: no library builds a grid multigrid over an arbitrary free-pixel set,
and an algebraic one such as pyamg spends more on its set-up than this whole solve; the Rust
kernel has the same solve, native/kernel/src/multigrid.rs, ``sparsescan._native.harmonic_fill``,
which ``biharmonic(engine="native")`` uses: 20-28 ms a 463 x 370 oracle frame against 124-217 ms
here, ``python benchmarks/bench_harmonic.py``; results within 1e-8 of these at tolerance 1e-10,
tests/test_multigrid.py; this module is its reference):

- level operators of the same form, K = (edge weights along x, along y, diagonal d, active
  pixels), each the exact Galerkin product P^T K P of the finer one, where P repeats a coarse
  pixel onto the active pixels of its 2 x 2 block (aggregation): edges inside a block cancel,
  edges across blocks add up, d adds up;
- smoothing: red-black Gauss-Seidel, red then black before the coarse correction and black then
  red after it, so that the V-cycle is a symmetric operator and may precondition CG;
- the coarsest level (at most ``COARSEST_UNKNOWNS`` active pixels) solved directly;
- the coarse correction scaled by ``OVER_CORRECTION``, as aggregation multigrid needs, so that
  the CG steps grow only slowly with the number of levels (the log of the image size).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Coarsen while a level has more active pixels than this; the coarsest is solved directly.
COARSEST_UNKNOWNS = 256
#: Gauss-Seidel sweeps (red and black each) before and after each coarse correction (the Rust
#: kernel's fused row passes do one; a change here needs one there).
SMOOTHING_SWEEPS = 1
#: The coarse correction's scale. A piecewise-constant prolongation underestimates smooth errors,
#: and unscaled its CG steps grow with every level (10 / 16 / 23 / 31 to 1e-8 on a hole 32 / 64 /
#: 128 / 256 pixels wide); scaled by 1.8 they are 10 / 11 / 12 / 13 (``python
#: benchmarks/bench_harmonic.py --over-correction``; tests/test_multigrid.py bounds the growth).
#: A constant scale keeps the V-cycle symmetric.
OVER_CORRECTION = 1.8


@dataclass(frozen=True)
class Level:
    """One level's operator: ``wx`` (H, W-1) and ``wy`` (H-1, W) edge weights, ``diagonal``
    (H, W) and the ``active`` (H, W) pixels (unknowns); inactive pixels have no weight."""

    wx: NDArray[np.float64]
    wy: NDArray[np.float64]
    diagonal: NDArray[np.float64]
    active: NDArray[np.bool_]

    @property
    def shape(self) -> tuple[int, int]:
        height, width = self.active.shape
        return height, width

    def apply(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """K u on the active pixels (0 elsewhere)."""
        out = self.diagonal * u
        flow_x = self.wx * (u[:, :-1] - u[:, 1:])
        out[:, :-1] += flow_x
        out[:, 1:] -= flow_x
        flow_y = self.wy * (u[:-1] - u[1:])
        out[:-1] += flow_y
        out[1:] -= flow_y
        out[~self.active] = 0.0
        return out

    def degree(self) -> NDArray[np.float64]:
        """K's diagonal: d plus the weights of each pixel's edges (1 on inactive pixels)."""
        total = self.diagonal.copy()
        total[:, :-1] += self.wx
        total[:, 1:] += self.wx
        total[:-1] += self.wy
        total[1:] += self.wy
        total[~self.active] = 1.0
        return total

    def coarsened(self) -> Level:
        """P^T K P for the 2 x 2 aggregation P (odd sides padded with an inactive row/column)."""
        height, width = self.shape
        h, w = (height + 1) // 2, (width + 1) // 2
        active = block_sums(self.active.astype(np.int8), (h, w)) > 0
        diagonal = block_sums(self.diagonal, (h, w))
        # Fine x-edges from column 2J+1 to 2J+2 join coarse columns J and J+1.
        wx = _padded(self.wx, 2 * h, 2 * w - 1)[:, 1::2][:, :w - 1]
        wx = wx.reshape(h, 2, w - 1).sum(axis=1)
        wy = _padded(self.wy, 2 * h - 1, 2 * w)[1::2][:h - 1]
        wy = wy.reshape(h - 1, w, 2).sum(axis=2)
        return Level(wx=wx, wy=wy, diagonal=diagonal, active=active)


def _padded(array: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``array`` in the top-left corner of zeros (rows, cols), of its dtype."""
    out = np.zeros((rows, cols), array.dtype)
    out[:array.shape[0], :array.shape[1]] = array
    return out


def block_sums(fine: np.ndarray, coarse_shape: tuple[int, int]) -> np.ndarray:
    """The sums of the 2 x 2 blocks of ``fine`` (odd sides padded with zeros), of its dtype: the
    restriction P^T of the aggregation, and the coarsening of the biharmonic cascade's pyramid."""
    h, w = coarse_shape
    return _padded(fine, 2 * h, 2 * w).reshape(h, 2, w, 2).sum(axis=(1, 3), dtype=fine.dtype)


def repeated_blocks(coarse: np.ndarray, fine_shape: tuple[int, int]) -> np.ndarray:
    """Each coarse pixel repeated 2 x 2, cropped to ``fine_shape``: the aggregation P."""
    return np.repeat(np.repeat(coarse, 2, axis=0), 2, axis=1)[:fine_shape[0], :fine_shape[1]]


def fine_level(constrained: NDArray[np.bool_]) -> Level:
    """The operator of the harmonic fill: unit edges between free pixels; each free pixel's
    constrained neighbours in its diagonal."""
    free = ~constrained
    both_x = free[:, :-1] & free[:, 1:]
    both_y = free[:-1] & free[1:]
    diagonal = np.zeros(constrained.shape)
    diagonal[:, :-1] += free[:, :-1] & constrained[:, 1:]
    diagonal[:, 1:] += free[:, 1:] & constrained[:, :-1]
    diagonal[:-1] += free[:-1] & constrained[1:]
    diagonal[1:] += free[1:] & constrained[:-1]
    return Level(wx=both_x.astype(np.float64), wy=both_y.astype(np.float64), diagonal=diagonal, active=free)


def right_hand_side(values: NDArray[np.float64], constrained: NDArray[np.bool_]) -> NDArray[np.float64]:
    """b: the sum of each free pixel's constrained neighbours' values (``values`` 0 elsewhere)."""
    fixed = np.where(constrained, values, 0.0)
    b = np.zeros(values.shape)
    b[:, :-1] += fixed[:, 1:]
    b[:, 1:] += fixed[:, :-1]
    b[:-1] += fixed[1:]
    b[1:] += fixed[:-1]
    b[constrained] = 0.0
    return b


class Hierarchy:
    """The levels of one sample pattern, built once and used by every V-cycle."""

    def __init__(self, finest: Level) -> None:
        self.levels = [finest]
        # Coarsening goes on when a side has reached 1 (a 1 x 2 block is an aggregate too), so
        # that the directly solved level stays small on a thin image as well; the 1 x 1 level has
        # at most one active pixel, so this ends.
        while np.count_nonzero(self.levels[-1].active) > COARSEST_UNKNOWNS:
            self.levels.append(self.levels[-1].coarsened())
        self.degrees = [level.degree() for level in self.levels]
        self.colours = []
        for level in self.levels:
            rows, cols = np.indices(level.shape)
            red = ((rows + cols) % 2 == 0) & level.active
            self.colours.append((red, ~red & level.active))
        self._coarsest = _dense_inverse(self.levels[-1])

    def v_cycle(self, residual: NDArray[np.float64], depth: int = 0) -> NDArray[np.float64]:
        """An approximate solution e of K e = residual at level ``depth`` (symmetric in residual)."""
        level = self.levels[depth]
        if depth == len(self.levels) - 1:
            active = level.active.ravel()
            out = np.zeros(level.shape)
            out.ravel()[active] = self._coarsest @ residual.ravel()[active]
            return out
        red, black = self.colours[depth]
        degree = self.degrees[depth]
        error = np.zeros(level.shape)
        for _ in range(SMOOTHING_SWEEPS):
            self._sweep(level, degree, error, residual, red)
            self._sweep(level, degree, error, residual, black)
        rest = residual - level.apply(error)
        correction = self.v_cycle(block_sums(rest, self.levels[depth + 1].shape), depth + 1)
        error += OVER_CORRECTION * np.where(level.active, repeated_blocks(correction, level.shape), 0.0)
        for _ in range(SMOOTHING_SWEEPS):
            self._sweep(level, degree, error, residual, black)
            self._sweep(level, degree, error, residual, red)
        return error

    @staticmethod
    def _sweep(level: Level, degree: np.ndarray, error: np.ndarray, residual: np.ndarray,
               colour: np.ndarray) -> None:
        """Gauss-Seidel on one colour: its pixels have no neighbour of their own colour."""
        update = (residual - level.apply(error)) / degree
        error[colour] += update[colour]



def _dense_inverse(level: Level) -> NDArray[np.float64]:
    """K^-1 on the active pixels of a small level, from its assembled matrix."""
    active = np.flatnonzero(level.active.ravel())
    count = active.size
    if count == 0:  # every pixel sampled: nothing to solve
        return np.zeros((0, 0))
    basis = np.zeros((count,) + level.shape)
    basis.reshape(count, -1)[np.arange(count), active] = 1.0
    matrix = np.stack([level.apply(b).ravel()[active] for b in basis])
    return np.asarray(np.linalg.inv(matrix), dtype=np.float64)


def harmonic_fill(values: NDArray[np.float64], constrained: NDArray[np.bool_], *, tolerance: float = 1e-6,
                  max_iterations: int = 200, start: NDArray[np.float64] | None = None
                  ) -> tuple[NDArray[np.float64], int, float]:
    """The harmonic interpolant (H, W) equal to ``values`` where ``constrained``.

    Conjugate gradient on K z_F = b preconditioned by one V-cycle, from ``start`` (default: the
    mean of the constraints), until the residual norm falls below ``tolerance`` times that of b
    or after ``max_iterations``. Returns (map, iterations, relative residual).
    """
    level = fine_level(constrained)
    b = right_hand_side(values, constrained)
    z = np.where(constrained, values, values[constrained].mean() if start is None else start)
    z = z.astype(np.float64)
    hierarchy = Hierarchy(level)
    free_part = np.where(constrained, 0.0, z)
    residual = b - level.apply(free_part)
    scale = float(np.linalg.norm(b)) or 1.0
    relative = float(np.linalg.norm(residual)) / scale
    if relative <= tolerance:
        return z, 0, relative
    preconditioned = hierarchy.v_cycle(residual)
    direction = preconditioned.copy()
    rz = float(np.vdot(residual, preconditioned))
    used = 0
    for used in range(1, max_iterations + 1):
        product = level.apply(direction)
        step = rz / float(np.vdot(direction, product))
        free_part += step * direction
        residual -= step * product
        relative = float(np.linalg.norm(residual)) / scale
        if relative <= tolerance:
            break
        preconditioned = hierarchy.v_cycle(residual)
        rz_next = float(np.vdot(residual, preconditioned))
        direction *= rz_next / rz
        direction += preconditioned
        rz = rz_next
    z = np.where(constrained, values, free_part)
    return z, used, relative


__all__ = ["COARSEST_UNKNOWNS", "Hierarchy", "Level", "block_sums", "fine_level", "harmonic_fill",
           "repeated_blocks", "right_hand_side"]
