"""The ADMM core of [13]: one iteration at a time, on given sparsity terms.

:class:`ADMMSolver` holds the iterates of the splitting written out in
:mod:`sparsescan.reconstruct.admm` (x, r, u_l, v and the multipliers) and runs one exact
iteration per :meth:`~ADMMSolver.step`; :class:`SparsityTerm` is one ``lambda ||W Phi x||_1``
term. The x-step is one real FFT pair (:class:`FourierSolver`), the u- and v-steps are the
shared soft threshold of :mod:`sparsescan.reconstruct.proximal`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
import scipy.fft

from ..operators.base import ImageOperator
from ..operators.differences import PeriodicGradient
from .proximal import soft_threshold

__all__ = ["ADMMSolver", "SparsityTerm", "FourierSolver", "objective", "shrink_step"]

#: The map Phi^# the x-step applies to rho u - y: Phi^T, or a left inverse of Phi.
Synthesis = Callable[[np.ndarray], np.ndarray]


@dataclass
class SparsityTerm:
    """One ``lambda ||W Phi x||_1`` term of the objective.

    ``transform`` is Phi; ``synthesis`` the map the x-step applies to ``rho u - y`` (Phi's
    adjoint, or its left inverse when Phi is only nearly tight, see the admm module);
    ``weight`` is lambda, ``penalty`` the current rho of ``u = Phi x`` (the schedule changes
    it); ``lowpass`` the coefficients W leaves unpenalised.
    """

    name: str
    transform: ImageOperator
    synthesis: Synthesis
    weight: float
    penalty: float
    lowpass: slice

    def __post_init__(self) -> None:
        if not isinstance(self.transform, ImageOperator):
            raise TypeError(f"transform must be an ImageOperator; got {type(self.transform).__name__}")
        if not callable(self.synthesis):
            raise TypeError(f"synthesis must be callable; got {type(self.synthesis).__name__}")
        if not isinstance(self.lowpass, slice):
            raise TypeError(f"lowpass must be a slice of the coefficients; got {type(self.lowpass).__name__}")

    def analysis(self, x: np.ndarray) -> np.ndarray:
        """Phi x."""
        return self.transform.forward(x)


class ADMMSolver:
    """The stateful core: one ``step()`` is one ADMM iteration of [13] (see the module docstring).

    ``mask`` (H, W) bool marks the returned samples, ``data`` holds their values (anything
    elsewhere is ignored); ``terms`` are the sparsity terms, ``beta`` the TV weight, ``mu`` and
    ``gamma`` the initial penalties of r = x and v = D x.
    """

    def __init__(self, mask: np.ndarray, data: np.ndarray, terms: list[SparsityTerm], *, beta: float,
                 mu: float, gamma: float, penalty_decay: float, residual_growth: float,
                 initial: np.ndarray | None = None) -> None:
        self.mask = np.asarray(mask, dtype=bool)
        self.shape = self.mask.shape
        self._weight = self.mask.astype(np.float64)
        self._data = np.where(self.mask, np.nan_to_num(np.asarray(data, dtype=np.float64)), 0.0)
        self.terms = terms
        self.beta = beta
        self.mu = mu
        self.gamma = gamma
        self.penalty_decay = penalty_decay
        self.residual_growth = residual_growth
        self.difference = PeriodicGradient(self.shape)
        self._fourier = FourierSolver(self.difference)
        # [13] starts from b itself: the samples, zero elsewhere.
        x = self._data.copy() if initial is None else np.array(initial, dtype=np.float64)
        self.x = x
        self.r = x.copy()
        self.coefficients = [term.analysis(x) for term in terms]
        self.u = [c.copy() for c in self.coefficients]
        self.dx = self.difference.forward(x)
        self.v = self.dx.copy()
        self.w = np.zeros(self.shape)
        # The multipliers of u_l = Phi_l x and v = D x are kept scaled, y_l / rho_l and z / gamma
        # (the ``y`` and ``z`` properties give them unscaled): the shrinkage then needs two passes
        # over the coefficients fewer per iteration, and only a penalty change rescales them.
        self._scaled = [np.zeros_like(c) for c in self.coefficients] + [np.zeros_like(self.v)]
        self._sampled_data = self._weight * self._data
        # 1 / (S^T S + mu), rebuilt when mu changes.
        self._inverse_mu: float | None = None
        self._inverse: np.ndarray | None = None
        self._rhs = np.empty(self.shape)
        self._scratch = [np.empty_like(c) for c in self.coefficients] + [np.empty_like(self.v)]
        # r = x, u = Phi x, v = D x at the start: every residual is 0, so (as in the toolbox) any
        # residual on the first iteration counts as growth.
        self._residuals = [0.0] * (len(terms) + 2)
        self.iterations = 0

    @property
    def y(self) -> list[np.ndarray]:
        """The multipliers y_l of u_l = Phi_l x (unscaled)."""
        return [term.penalty * scaled for term, scaled in zip(self.terms, self._scaled)]

    @y.setter
    def y(self, values: Iterable[ArrayLike]) -> None:
        self._scaled[:-1] = [np.array(v, dtype=np.float64) / t.penalty for t, v in zip(self.terms, values)]

    @property
    def z(self) -> np.ndarray:
        """The multiplier z of v = D x (unscaled)."""
        return self.gamma * self._scaled[-1]

    @z.setter
    def z(self, value: ArrayLike) -> None:
        self._scaled[-1] = np.array(value, dtype=np.float64) / self.gamma

    # -- one iteration -------------------------------------------------------------------------

    def step(self) -> dict[str, Any]:
        """One ADMM iteration; returns its record (objective, relative change, penalties)."""
        # Large temporaries go into buffers kept across iterations, so a step allocates only what
        # the transforms return. (Measured: this saves little time; the passes over memory, not
        # the allocations, are what the arithmetic costs.)
        scratch = self._scratch
        rhs = np.multiply(self.r, self.mu, out=self._rhs)
        rhs -= self.w
        # rho u - y = rho (u - y / rho), likewise for gamma v - z.
        for index, term in enumerate(self.terms):
            combined = np.subtract(self.u[index], self._scaled[index], out=scratch[index])
            combined *= term.penalty
            rhs += term.synthesis(combined)
        combined = np.subtract(self.v, self._scaled[-1], out=scratch[-1])
        combined *= self.gamma
        rhs += self.difference.adjoint(combined)
        x = self._fourier.solve(rhs, self.mu + sum(t.penalty for t in self.terms), self.gamma)

        residuals = []
        # r = (S b + w + mu x) / (S + mu), then w <- w - mu (r - x).
        r = np.multiply(x, self.mu, out=self.r)
        r += self.w
        r += self._sampled_data
        inverse = self._inverse
        if inverse is None or self._inverse_mu != self.mu:
            inverse = self._inverse = 1.0 / (self._weight + self.mu)
            self._inverse_mu = self.mu
        r *= inverse
        gap = np.subtract(r, x, out=self._rhs)
        residuals.append(_norm(gap))
        gap *= self.mu
        self.w -= gap
        for index, term in enumerate(self.terms):
            coefficients = term.analysis(x)
            residuals.append(shrink_step(coefficients, self.u[index], self._scaled[index],
                                          term.weight / term.penalty, term.lowpass, scratch[index]))
            self.coefficients[index] = coefficients
        dx = self.difference.forward(x)
        residuals.append(shrink_step(dx, self.v, self._scaled[-1], self.beta / self.gamma, None, scratch[-1]))

        grew = [new >= self.residual_growth * old for new, old in zip(residuals, self._residuals)]
        if grew[0]:
            self.mu *= self.penalty_decay
        for index, (term, flag) in enumerate(zip(self.terms, grew[1:-1])):
            if flag:
                term.penalty *= self.penalty_decay
                self._scaled[index] /= self.penalty_decay  # y unchanged, y / rho rescaled
        if grew[-1]:
            self.gamma *= self.penalty_decay
            self._scaled[-1] /= self.penalty_decay
        self._residuals = residuals

        self.iterations += 1
        norm = _norm(x)
        moved = _norm(np.subtract(x, self.x, out=self._rhs))
        change = moved / norm if norm > 0 else moved
        self.x, self.dx = x, dx
        record = {"objective": self._objective_in_place(), "relative_change": change,
                  "mu": self.mu, "gamma": self.gamma}
        for term in self.terms:
            record[f"rho_{term.name}"] = term.penalty
        return record

    def _objective_in_place(self) -> float:
        """The objective at the current x from the Phi_l x and D x of this iteration."""
        misfit = np.subtract(self.x, self._data, out=self._rhs)
        misfit *= self._weight
        value = 0.5 * _norm(misfit) ** 2
        for index, (term, c) in enumerate(zip(self.terms, self.coefficients)):
            magnitude = np.abs(c, out=self._scratch[index])
            magnitude[term.lowpass] = 0.0
            value += term.weight * float(magnitude.sum())
        return value + self.beta * float(np.abs(self.dx, out=self._scratch[-1]).sum())

    # -- the objective -------------------------------------------------------------------------

    def objective(self, x: np.ndarray) -> float:
        """1/2 ||S x - b||^2 + sum_l lambda_l ||W_l Phi_l x||_1 + beta ||D x||_1 at ``x``."""
        return objective(np.asarray(x, dtype=np.float64), self.mask, self._data, self.terms, self.beta)


def objective(x: np.ndarray, mask: np.ndarray, data: np.ndarray, terms: Sequence[SparsityTerm],
              beta: float) -> float:
    """1/2 ||S x - b||^2 + sum_l lambda_l ||W_l Phi_l x||_1 + beta ||D x||_1 (``mask`` is S)."""
    return _objective_from(x, mask, data, terms, beta, [t.analysis(x) for t in terms],
                           PeriodicGradient(x.shape).forward(x))


def _objective_from(x: np.ndarray, mask: np.ndarray, data: np.ndarray, terms: Sequence[SparsityTerm], beta: float,
                    coefficients: Sequence[np.ndarray], dx: np.ndarray) -> float:
    value = 0.5 * _norm((x - data)[mask]) ** 2
    for term, c in zip(terms, coefficients):
        value += term.weight * (float(np.abs(c).sum()) - float(np.abs(c[term.lowpass]).sum()))
    return value + beta * float(np.abs(dx).sum())


def shrink_step(analysed: np.ndarray, u: np.ndarray, scaled: np.ndarray, threshold: float,
                 unpenalised: slice | None, scratch: np.ndarray) -> float:
    """The u-step u = soft(Phi x + y / rho, t) and the multiplier step y <- y - rho (u - Phi x),
    in scaled form (``scaled`` = y / rho), written over ``u`` and ``scaled`` in place; returns the
    residual ||u - Phi x||.

    With s = Phi x + y / rho and c = clip(s, -t, t): u = s - c, and the new scaled multiplier is
    y / rho - (s - c - Phi x) = c. Entries in ``unpenalised`` (the lowpass, W = 0) are not
    shrunk: there c = 0. ``scratch`` is a buffer of the same shape.
    """
    np.add(analysed, scaled, out=u)
    soft_threshold(u, threshold, out=u, projection=scaled, unpenalised=unpenalised)
    return _norm(np.subtract(u, analysed, out=scratch))


class FourierSolver:
    """Solves (c I + gamma D^T D) x = rhs for periodic D with one real 2-D FFT pair.

    The real-input transform halves the work along the axis it runs on first; putting the
    *cheaper* axis there leaves the costlier one (a prime length such as 463 needs Bluestein's
    algorithm) with half as many 1-D transforms. On 370 x 463 that is about 40 % of the FFT time.
    """

    def __init__(self, difference: PeriodicGradient) -> None:
        height, width = difference.shape_in
        gram = difference.gram_symbol(half=False)
        self.shape = (height, width)
        if _fft_cost(height) < _fft_cost(width):
            self.axes = (1, 0)
            self.sizes = (width, height)
            self.gram = np.ascontiguousarray(gram[: height // 2 + 1, :])
        else:
            self.axes = (0, 1)
            self.sizes = (height, width)
            self.gram = np.ascontiguousarray(gram[:, : width // 2 + 1])
        # The penalties change only when the schedule decays one: the denominator is rebuilt then.
        self._denominator_for: tuple[float, float] | None = None
        self._denominator = np.empty_like(self.gram)

    def solve(self, rhs: np.ndarray, constant: float, gamma: float) -> np.ndarray:
        spectrum = scipy.fft.rfft2(rhs, axes=self.axes, workers=1)
        if self._denominator_for != (constant, gamma):
            np.multiply(self.gram, gamma, out=self._denominator)
            self._denominator += constant
            self._denominator_for = (constant, gamma)
        spectrum /= self._denominator
        # The spectrum is this call's own: the inverse may work in it rather than in a copy.
        return scipy.fft.irfft2(spectrum, s=self.sizes, axes=self.axes, workers=1, overwrite_x=True)


def _fft_cost(n: int) -> int:
    """The largest prime factor of n: what decides pocketfft's cost for a length n."""
    largest, factor = 1, 2
    while factor * factor <= n:
        while n % factor == 0:
            largest, n = factor, n // factor
        factor += 1
    return max(largest, n)


def _norm(values: np.ndarray) -> float:
    # einsum rather than np.linalg.norm: the latter goes through BLAS dot, whose thread pool costs
    # more than the sum itself at these sizes when the cores are shared.
    flat = values.reshape(-1)
    return math.sqrt(float(np.einsum("i,i->", flat, flat)))
