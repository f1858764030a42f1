"""L1-TV2 reconstruction of Ma et al. [24], [25]: the depth whose second differences are sparsest.

    minimise  ||TV2 z||_1   subject to   |z_i - y_i| <= epsilon  at every returned sample i

(epsilon = 0: the samples are reproduced exactly). TV2 stacks the vertical and horizontal
[1 -2 1] differences ("L1") and, for "L1-diag", the mixed term (see
:mod:`sparsescan.operators.second_order`). Piecewise-planar surfaces have sparse TV2, so the
minimiser bends only along creases and depth edges.

Solver
------
The reference solves a smoothed version with NESTA (mu = 1e-3, continuation). Here the exact,
non-smooth problem is solved by the primal-dual hybrid gradient method of Chambolle and Pock
(2011), primal step first (Condat's ordering). Why this one:

- both proximal steps are closed-form and O(N): the dual step clips to [-1, 1] (the conjugate
  of the L1 norm) and the primal step projects onto the sample constraints (set the samples,
  or clip them to [y - epsilon, y + epsilon]); no linear system is solved, unlike ADMM, whose
  z-update here is a masked biharmonic system (an ADMM splitting z = v to keep that system
  unmasked, solved in the eigenbasis of the 1-D second-difference Gram matrices, was tried:
  about 10x slower per iteration and no faster to converge);
- the primal iterate is feasible at every iteration, so ``objective`` is always the L1 norm of
  TV2 at an admissible depth map, directly comparable with the reference's value;
- one forward and one adjoint TV2 per iteration, a few passes over the image each; in the Rust
  kernel (``engine="native"``, the default when built) the whole iteration is one pass down the
  rows, in the same operations in the same order, so the iterates are numpy's bit for bit: at
  1216x352 (a KITTI scan) 0.69 ms an iteration for "L1" and 1.05-1.07 ms for "L1-diag", against
  1.45-1.48 and 2.41-2.61 ms in numpy, and 1.13 and 1.55 ms in the four-pass kernel before it
  (``python benchmarks/bench_completion.py --iteration``, one core, the two builds alternated).

It starts from the real-time biharmonic fill of the samples (:mod:`.biharmonic`, its harmonic
hole fill, where the pattern takes one, stopped at :data:`START_HOLE_TOLERANCE`; about 10 ms
at 463x370) and a zero dual. The reference starts from linear interpolation; a Delaunay
triangulation of 10^4 samples costs 0.3-0.5 s, more than the iterations after it, and the
smoother start ends no worse (knn, Art and Moebius at xi = 0.1 / 0.2: PSNR +0.03 to +0.36 dB,
objective within 0.1 %, the same number of iterations +-10 %; benchmarks/bench_realtime.py). The step product obeys sigma * tau * ||TV2||^2 <= 1 with ||TV2||^2 <= 32 for both
variants (the sup of the operator's Fourier symbol, 16 sin^4(a/2) + 16 sin^4(b/2) +
4 sin^2 a sin^2 b, reached at a = b = pi).

The minimiser need not be unique (this is a linear programme with flat faces): on Middlebury,
runs with different step sizes reach the same objective to 1e-5 relative at depth maps whose PSNR
differ by up to ~0.1 dB. "Converged PSNR" therefore means the limit of this solver at its
default steps, and ``objective`` is the number to compare across solvers.

Stopping: the relative change ||z_k - z_{k-1}|| / ||z_k|| averaged over the last few iterations
falls below ``tol``, or ``max_iterations`` is reached. No-return samples (NaN) carry no
constraint: those pixels are free like any other unmeasured one.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validate import check_choice, check_positive_int, check_positive_real
from ..limits import MAX_SOLVER_ITERATIONS
from ..acquisition import Acquisition
from ..engine import ENGINES, native_function, resolve_engine
from ..operators.base import check_image_shape
from ..operators.second_order import TV2, TV2_VARIANTS
from .biharmonic import biharmonic
from ..options import OptionsRecord, option
from .interpolate import sample_pattern
from .proximal import project_box_at, project_linf_ball
from .reconstructor import Reconstructor
from .result import ReconstructionInfo

#: One iteration in the Rust kernel; None without the kernel (numpy runs it).
_native_step: Callable[..., tuple[float, float]] | None = native_function("l1_tv2_step")


#: sup over frequencies of |symbol of TV2|^2, for both variants (see the module docstring).
TV2_NORM_SQUARED = 32.0

#: 5e-5 rather than 2e-5: from the biharmonic start it stops after about half the iterations at
#: the same PSNR (within 0.01 dB; k-NN on Art and Moebius at xi = 0.1 / 0.2, objective about
#: 0.7 % higher), which brings a 463x370 frame at xi = 0.1 to about 0.18-0.24 s on one core with
#: the kernel's iteration, 0.31-0.38 s with numpy's (benchmarks/bench_realtime.py: "l1-tv2"
#: against "l1-tv2 tol=2e-5").
DEFAULT_TOL = 5e-5
DEFAULT_MAX_ITERATIONS = 2000
#: The residual at which the start's harmonic hole fill stops (where the pattern takes one, a
#: camera plane's): 1e-3 rather than biharmonic's own 1e-5 takes 8 multigrid steps instead of 13
#: (a third of the start's time) and leaves the iterations and the result where they were: on
#: drive 0009's frames 8-9 and the object frame, medians of 126 / 144 iterations ("L1" /
#: "L1-diag") and 236 / 261 on the object frame against 236 / 260, RMSE within 1 mm (``python
#: benchmarks/bench_completion.py --frames 8,9 --methods l1-tv2,l1-tv2-diag --repeats 1``, run
#: before and after).
START_HOLE_TOLERANCE = 1e-3
#: The dual step (the primal one is 1 / (32 sigma)). Chosen by measurement on Middlebury (Art at
#: 10 % and 20 %, random, k-NN and grid patterns; Moebius k-NN 10 %) among 5, 10, 20 and 30: the
#: one whose PSNR settles soonest over both variants.
#: Depth is on [0, 1], so the balance between the two steps does not depend on the scene's unit.
DEFAULT_SIGMA = 10.0


@dataclass(frozen=True)
class L1TV2Options(OptionsRecord):
    """The options of :func:`l1_tv2` (``"l1-tv2"``, ``"l1-tv2-diag"``): its signature's defaults are these."""

    epsilon: float = option(0.0, check="nonnegative", help="Constraint half-width on the normalised depth (0: exact).")
    tol: float = option(DEFAULT_TOL, check="fraction", help="Stop when the mean relative change is below this.")
    max_iterations: int = option(DEFAULT_MAX_ITERATIONS, check="positive_int", maximum=MAX_SOLVER_ITERATIONS,
                                 help="Iteration cap.")
    sigma: float = option(DEFAULT_SIGMA, check="positive", help="Dual step of the primal-dual solver.")
    initial: object = option(None, optional=True, cli=False, help="Starting depth (H, W); None: the biharmonic fill.")
    engine: str | None = option(None, check="choice", choices=ENGINES, optional=True, cli=False,
                                help="Rust kernel or numpy for each iteration (default: native when built).")
_STOP_WINDOW = 5


class L1TV2Solver:
    """The stateful PDHG core: ``step()`` runs one iteration and returns its record.

    The iteration runs in float32: it is memory-bound, and single precision halves the traffic
    (about 2.5x faster per iteration here) while staying far below the accuracy any depth map
    needs. ``result()`` returns the float64 estimate with the samples set exactly.

    ``engine="native"`` runs each iteration in the Rust kernel (``_native.l1_tv2_step``), in place
    and operation for operation as ``_step_numpy``, so the iterates (``z`` and ``dual``) are the
    same bit for bit; it keeps neither K z nor K^T p (``_kz`` and ``_ktp`` are numpy's alone, and
    stay at their start values there) but forms both from ``z`` and ``dual`` as it goes. The two
    sums it records (the objective and the relative change) are summed in another order there,
    so they agree with numpy's to rounding. It needs float32: with another ``dtype``,
    ``engine=None`` runs numpy and ``engine="native"`` is refused.
    """

    def __init__(self, shape, sample_indices, sample_values, *, variant: str = "L1",
                 epsilon: float = 0.0, initial: np.ndarray | None = None,
                 sigma: float = DEFAULT_SIGMA, dtype=np.float32, engine: str | None = None) -> None:
        self.variant = check_choice(variant, name="variant", choices=TV2_VARIANTS)
        self.epsilon = check_positive_real(epsilon, name="epsilon", allow_zero=True)
        self.sigma = check_positive_real(sigma, name="sigma")
        self.tau = 1.0 / (self.sigma * TV2_NORM_SQUARED)
        try:
            self.shape = check_image_shape(shape, minimum=3)
        except ValueError as error:
            raise ValueError(f"L1-TV2 needs an image of at least 3 x 3 pixels: {error}") from None
        self._dtype = np.dtype(dtype)
        self._diag = self.variant == "L1-diag"
        self._indices = np.asarray(sample_indices, dtype=np.int64)
        values = np.asarray(sample_values, dtype=np.float64)
        self._low64, self._high64 = values - self.epsilon, values + self.epsilon
        self._low, self._high = self._low64.astype(self._dtype), self._high64.astype(self._dtype)
        if initial is None:
            initial = np.zeros(self.shape)
        self.z = np.array(initial, dtype=self._dtype).reshape(self.shape)
        self._project(self.z, self._low, self._high)
        self.iteration = 0
        self._kz = self._forward(self.z)
        self.dual = [np.zeros_like(part) for part in self._kz]
        self._ktp = np.zeros(self.shape, dtype=self._dtype)
        self.objective = self._l1(self._kz)
        self._changes: list[float] = []
        self.engine = resolve_engine(engine)
        if self.engine == "native" and (self._dtype != np.float32 or self.z.size > np.iinfo(np.uint32).max):
            # The kernel's iteration is float32 and its indices uint32: None falls back to numpy.
            if engine == "native":
                raise ValueError(f"engine='native' runs the iteration in float32 on at most 2**32 - 1 pixels; "
                                 f"got dtype {self._dtype} and {self.z.size} pixels (use engine='numpy')")
            self.engine = "numpy"
        if self.engine == "native":
            # The kernel's one pass down the rows clips each row's samples as it goes: in increasing
            # order (a stable sort, so that a repeated index keeps its bounds' order).
            order = np.argsort(self._indices, kind="stable")
            self._indices_u32 = self._indices[order].astype(np.uint32)
            self._native_low, self._native_high = self._low[order], self._high[order]

    # -- the operator, written into fresh arrays without temporaries ------------------------
    def _forward(self, z: np.ndarray) -> list[np.ndarray]:
        vertical = np.add(z[:-2], z[2:])
        vertical -= z[1:-1]
        vertical -= z[1:-1]
        horizontal = np.add(z[:, :-2], z[:, 2:])
        horizontal -= z[:, 1:-1]
        horizontal -= z[:, 1:-1]
        parts = [vertical, horizontal]
        if self._diag:
            # Dxy = -1/2 Bv Bh with the centred differences B = [-1 0 1]: two passes, not four.
            across = np.subtract(z[:, 2:], z[:, :-2])
            mixed = np.subtract(across[:-2], across[2:])
            mixed *= 0.5
            parts.append(mixed)
        return parts

    def _adjoint(self, parts: list[np.ndarray]) -> np.ndarray:
        out = np.zeros(self.shape, dtype=self._dtype)
        vertical, horizontal = parts[0], parts[1]
        out[:-2] += vertical
        out[1:-1] -= vertical
        out[1:-1] -= vertical
        out[2:] += vertical
        out[:, :-2] += horizontal
        out[:, 1:-1] -= horizontal
        out[:, 1:-1] -= horizontal
        out[:, 2:] += horizontal
        if self._diag:
            half = 0.5 * parts[2]
            across = np.zeros((self.shape[0], self.shape[1] - 2), dtype=self._dtype)
            across[:-2] += half
            across[2:] -= half
            out[:, 2:] += across
            out[:, :-2] -= across
        return out

    @staticmethod
    def _l1(parts: list[np.ndarray]) -> float:
        # Pairwise float32 summation (about 1e-6 relative) is enough for the per-iteration record;
        # the objective reported in ``info`` is recomputed in float64 at the final estimate.
        return float(sum(float(np.abs(part).sum()) for part in parts))

    def _project(self, z: np.ndarray, low: np.ndarray, high: np.ndarray) -> None:
        project_box_at(z, self._indices, low, high)

    # -- one iteration ------------------------------------------------------------------------
    def step(self) -> dict:
        """z <- P_C(z - tau K^T p);  p <- clip(p + sigma K(2 z_new - z), -1, 1)."""
        if self.engine == "native":
            assert _native_step is not None  # resolve_engine checked it
            self.objective, change = _native_step(self.z, self.dual, self._indices_u32, self._native_low,
                                                  self._native_high, sigma=self.sigma, tau=self.tau)
        else:
            change = self._step_numpy()
        self.iteration += 1
        self._changes.append(change)
        return {"iteration": self.iteration, "objective": self.objective, "relative_change": change}

    def _step_numpy(self) -> float:
        """The iteration in numpy (the reference the kernel follows); returns the relative change."""
        z_new = self._ktp
        z_new *= -self.tau
        z_new += self.z
        self._project(z_new, self._low, self._high)
        kz_new = self._forward(z_new)
        for p, kz_old, kz in zip(self.dual, self._kz, kz_new):
            # K(2 z_new - z) through linearity, reusing K z from the previous iteration.
            kz_old *= -1.0
            kz_old += kz
            kz_old += kz
            kz_old *= self.sigma
            p += kz_old
            project_linf_ball(p, 1.0, out=p)
        self._ktp = self._adjoint(self.dual)
        dz = np.subtract(z_new, self.z, out=self.z)
        change = float(np.linalg.norm(dz)) / max(float(np.linalg.norm(z_new)), 1e-30)
        self.z, self._kz = z_new, kz_new
        self.objective = self._l1(kz_new)
        return change

    def converged(self, tol: float) -> bool:
        if len(self._changes) < _STOP_WINDOW:
            return False
        return float(np.mean(self._changes[-_STOP_WINDOW:])) < tol

    def result(self) -> np.ndarray:
        """The estimate in float64, projected onto the constraints in float64."""
        z = self.z.astype(np.float64)
        self._project(z, self._low64, self._high64)
        return z

    def constraint_violation(self, z: np.ndarray) -> float:
        """max over samples of how far z_i lies outside [y_i - epsilon, y_i + epsilon]."""
        if self._indices.size == 0:
            return 0.0
        values = z.reshape(-1)[self._indices]
        excess = np.maximum(self._low64 - values, values - self._high64)
        return float(max(excess.max(), 0.0))


def tv2_objective(z: np.ndarray, *, variant: str = "L1") -> float:
    """||TV2 z||_1 in float64: the objective L1-TV2 minimises, for comparing solvers."""
    op = TV2(np.shape(z), variant=variant)
    return float(np.abs(op.forward(z)).sum())


def l1_tv2(acquisition: Acquisition, *, variant: str = "L1", epsilon: float = L1TV2Options.epsilon, callback=None,
           tol: float = L1TV2Options.tol, max_iterations: int = L1TV2Options.max_iterations,
           initial: np.ndarray | None = None,
           sigma: float = L1TV2Options.sigma, engine: str | None = None) -> tuple[np.ndarray, ReconstructionInfo]:
    """Minimise ||TV2 z||_1 subject to |z - y|_inf <= epsilon at the returned samples.

    Parameters
    ----------
    acquisition : Acquisition
        The samples; NaN values (no return) are left out of the constraints.
    variant : {"L1", "L1-diag"}
        Vertical + horizontal second differences, or those plus the mixed term.
    epsilon : float
        The constraint's half-width, >= 0, on the normalised [0, 1] depth scale.
    callback : callable or None
        ``callback(iteration, z, record)``, once per iteration; return True to stop.
    tol : float
        Stop when the mean relative change of z over the last 5 iterations is below it, in (0, 1).
    max_iterations : int
        At most this many iterations (>= 1).
    initial : numpy.ndarray or None
        The starting depth (H, W); the biharmonic fill of the samples when None.
    sigma : float
        The dual step (> 0); the primal step is 1 / (32 sigma).
    engine : {"native", "numpy"} or None
        Who runs each iteration: the Rust kernel or numpy, the same iterates bit for bit; None:
        native when built.

    Returns
    -------
    z : numpy.ndarray
        The (H, W) depth; it satisfies the constraints exactly.
    info : ReconstructionInfo
        ``info.objective`` is ||TV2 z||_1 at z; ``info.options["constraint_violation"]`` reports
        the measured excess over epsilon.

    Raises
    ------
    ValueError
        A value outside what is allowed (naming the parameter), or ``initial`` of another shape.
    TypeError
        A callback that is not callable.
    """
    check_choice(variant, name="variant", choices=TV2_VARIANTS)
    epsilon = check_positive_real(epsilon, name="epsilon", allow_zero=True)
    tol = check_positive_real(tol, name="tol")
    if tol >= 1.0:
        raise ValueError(f"tol must be in (0, 1); got {tol!r}")
    max_iterations = check_positive_int(max_iterations, name="max_iterations", maximum=MAX_SOLVER_ITERATIONS)
    engine = resolve_engine(engine)
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None; got {type(callback).__name__}")
    start = time.perf_counter()
    pattern = sample_pattern(acquisition)
    # The iteration runs on depth divided by the largest sample, so that its steps, its stopping
    # test, its iteration count and its biharmonic start (whose edge test is on the depth's
    # scale) do not depend on the depth's scale (a map normalised by 256 m instead of 80 m took
    # the 2,000-iteration cap instead of ~700 iterations before).
    peak = float(np.max(np.abs(pattern.values)))
    peak = peak if peak > 0 else 1.0
    if initial is None:
        scaled = Acquisition(shape=acquisition.shape, indices=pattern.indices, values=pattern.values / peak,
                             stages=(), sampler=acquisition.sampler, ratio_target=acquisition.ratio_target)
        initial = biharmonic(scaled, hole_tolerance=START_HOLE_TOLERANCE)[0] * peak
    else:
        initial = np.asarray(initial, dtype=np.float64)
        if initial.shape != acquisition.shape:
            raise ValueError(f"initial must have the acquisition's shape {acquisition.shape}; got {initial.shape}")
        if not np.all(np.isfinite(initial)):
            raise ValueError("initial must be finite everywhere")
    solver = L1TV2Solver(acquisition.shape, pattern.indices, pattern.values / peak, variant=variant,
                         epsilon=epsilon / peak, initial=initial / peak, sigma=sigma, engine=engine)
    setup_s = time.perf_counter() - start
    initial_objective = solver.objective * peak
    history = []
    converged = False
    stopped_by_callback = False
    while solver.iteration < max_iterations:
        record = solver.step()
        history.append({"iteration": record["iteration"], "objective": record["objective"] * peak,
                        "relative_change": record["relative_change"]})
        if callback is not None and callback(solver.iteration, solver.z * peak,
                                             dict(record, objective=record["objective"] * peak)) is True:
            stopped_by_callback = True
            break
        if solver.converged(tol):
            converged = True
            break
    z = solver.result() * peak
    # Back on the samples' own scale, the projection onto the constraints again, in float64: so
    # that they hold exactly there too (a product with peak is not exact).
    flat = z.reshape(-1)
    flat[pattern.indices] = np.clip(flat[pattern.indices], pattern.values - epsilon, pattern.values + epsilon)
    excess = np.maximum(pattern.values - epsilon - flat[pattern.indices], flat[pattern.indices] - pattern.values - epsilon)
    violation = float(max(excess.max(), 0.0)) if excess.size else 0.0
    objective = tv2_objective(z, variant=variant)
    wall = time.perf_counter() - start
    method = "l1-tv2" if variant == "L1" else "l1-tv2-diag"
    info = ReconstructionInfo(
        method=method, iterations=solver.iteration, objective=objective, wall_s=wall,
        converged=converged,
        options={"variant": variant, "epsilon": epsilon, "tol": tol, "max_iterations": max_iterations,
                 "solver": "pdhg", "engine": solver.engine, "sigma": solver.sigma, "tau": solver.tau,
                 "initial_objective": initial_objective,
                 "constraint_violation": violation, "depth_scale": peak,
                 "samples_used": int(pattern.indices.size), "setup_s": setup_s,
                 "stopped_by_callback": stopped_by_callback},
        history=tuple(history),
    )
    return z, info


L1_TV2 = Reconstructor("l1-tv2", l1_tv2, L1TV2Options,
                       "L1 of second differences [24] under the sample constraints (primal-dual).",
                       iterative=True, total_iterations=True, fixed={"variant": "L1"})
L1_TV2_DIAG = Reconstructor("l1-tv2-diag", l1_tv2, L1TV2Options, "L1-TV2 with the mixed second difference as well.",
                            iterative=True, total_iterations=True, fixed={"variant": "L1-diag"})
