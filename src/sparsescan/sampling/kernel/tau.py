"""tau, the root of g(tau) = sum_j min(tau a_j, 1) - K (eq. 7-8; docs/kernel.md §4, §4b); mirrors tau.rs.

Three solvers, as in the kernel:

- ``"exact"``: the tail sums in integers (exact, so in any order), the reference (0 iterations).
- ``"bisection"``: the binary search of Appendix B / Fig. 13 in binary64.
- ``"fixed"``: the same search on integers, the hardware path. The gradient is quantised to Q16
  (:func:`quantize`), probabilities are Q32 and tau is the integer multiplier m with
  ``p_j = min(m * a_q[j], 2^32)``, so ``tau = m * 2^-16``.

Every sum that decides the bisection is a sequential accumulation (``np.cumsum``), not
``np.sum``, whose pairwise summation would round differently from the kernel's plain loop.
Integer sums (the exact and fixed solvers') are exact, so their order does not matter: the
kernel finds the exact solver's rank by a selection, this reference by a sort.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validate import check_choice, check_positive_int

SOLVERS = ("exact", "bisection", "fixed")

#: Q32 probability 1.
FIXED_ONE = 1 << 32
#: Scale of the Q16 gradient.
GRADIENT_SCALE = 65536.0


def check_gradient(a: np.typing.ArrayLike) -> np.typing.NDArray[np.float64]:
    """The flattened gradient as float64, refused unless non-empty, finite and non-negative."""
    values = np.asarray(a, dtype=np.float64).ravel()
    if values.size == 0:
        raise ValueError("the gradient map must not be empty")
    if not np.all(np.isfinite(values)) or (values < 0).any():
        raise ValueError("the gradient map must be finite and non-negative")
    return values


def check_count(count: object, size: int) -> int:
    """K, an integer in [0, size]."""
    checked = check_positive_int(count, name="count", minimum=0)
    if checked > size:
        raise ValueError(f"count must be at most the number of pixels ({size}); got {checked}")
    return checked


def solve_tau(a: np.typing.ArrayLike, count: int, *, solver: str = "exact", iterations: int = 64) -> tuple[float, int]:
    """The root tau of g(tau) = sum_j min(tau a_j, 1) - count (eq. 8), and the iterations used.

    ``"bisection"`` stops when the expected count is within half a sample of ``count`` or after
    ``iterations``. Returns (inf, 0) in the degenerate case where ``count`` is at least the number
    of positive a_j (every such pixel is then taken with probability 1).
    """
    a = check_gradient(a)
    count = check_count(count, a.size)
    check_choice(solver, name="solver", choices=SOLVERS)
    iterations = check_positive_int(iterations, name="iterations")
    positive = a[a > 0]
    if count == 0:
        return 0.0, 0
    if count >= positive.size:
        return math.inf, 0
    if solver == "fixed":
        tau, used, _ = solve_tau_fixed(a, count, iterations)
        return tau, used
    if solver == "exact":
        return _tau_exact(a, count), 0
    return _tau_bisection(a, positive, count, iterations)


#: Bits of the exact solver's integer gradient (docs/kernel.md §4): q_j < 2^63.
EXACT_BITS = 63
#: The least scale exponent E, so that 2^(63 - E) and 2^(E - 63) are normal powers of two.
EXACT_SMALLEST_EXPONENT = -959


def _tau_exact(a: np.ndarray, count: int) -> float:
    """§4's exact solver: integer tail sums of q_j = floor(a_j 2^(63 - E)), exact in any order.

    ``f(r) = T_r - (K - r) s_r`` never decreases in r, so the smallest rank with f(r) >= 0 is
    found by bisection on the sorted q, with exact Python integers at each probe.
    """
    exponent = max(math.frexp(float(a.max()))[1], EXACT_SMALLEST_EXPONENT)
    q = np.floor(a * math.ldexp(1.0, EXACT_BITS - exponent)).astype(np.uint64)
    s = np.sort(q)[::-1]
    # Suffix sums in two 32-bit limbs: each stays below 2^32 * 2^32 in uint64.
    high_tail = np.cumsum((s >> np.uint64(32))[::-1], dtype=np.uint64)[::-1]
    low_tail = np.cumsum((s & np.uint64(2**32 - 1))[::-1], dtype=np.uint64)[::-1]

    def tail(r: int) -> int:
        return (int(high_tail[r]) << 32) + int(low_tail[r])

    def holds(r: int) -> bool:
        return (count - r) * int(s[r]) <= tail(r)

    lo, hi = 0, count - 1  # f(K - 1) >= 0 always: T_(K-1) >= s_(K-1)
    while lo < hi:
        mid = (lo + hi) // 2
        if holds(mid):
            hi = mid
        else:
            lo = mid + 1
    total = tail(lo)
    if total == 0:
        raise ValueError("the exact tau solver cannot weigh gradients below 2^-63 of the largest; "
                         "use solver='bisection' or 'fixed'")
    return (count - lo) / (float(total) * math.ldexp(1.0, exponent - EXACT_BITS))


def _tau_bisection(a: np.ndarray, positive: np.ndarray, count: int, iterations: int) -> tuple[float, int]:
    lo = 0.0
    hi = 1.0 / float(positive.min())
    mid = hi
    for it in range(1, iterations + 1):
        mid = 0.5 * (lo + hi)
        g = float(np.cumsum(np.minimum(mid * a, 1.0))[-1]) - count
        if abs(g) <= 0.5:
            return mid, it
        if g < 0:
            lo = mid
        else:
            hi = mid
    return mid, iterations


def probabilities(a: np.typing.ArrayLike, count: int, tau: float) -> np.typing.NDArray[np.float64]:
    """p_j = min(tau a_j, 1) (eq. 7), with the degenerate case of docs/kernel.md §4."""
    a = check_gradient(a)
    count = check_count(count, a.size)
    positive = a > 0
    nnz = int(positive.sum())
    if count >= nnz:
        p = np.ones(a.size)
        zero_p = (count - nnz) / (a.size - nnz) if a.size > nnz else 0.0
        p[~positive] = zero_p
        return p
    return np.minimum(tau * a, 1.0)


def quantize(a: np.typing.ArrayLike) -> np.typing.NDArray[np.uint64]:
    """Q16 gradient floor(a * 2^16 + 0.5), saturated to 2^32 - 1, as uint64."""
    q = np.floor(np.asarray(a, dtype=np.float64) * GRADIENT_SCALE + 0.5)
    return np.minimum(q, float(2**32 - 1)).astype(np.uint64)


def solve_tau_fixed(a: np.typing.ArrayLike, count: int, iterations: int = 64) -> tuple[float, int, int]:
    """The fixed-point bisection (docs/kernel.md §4b): (tau, iterations used, multiplier m),
    tau = m * 2^-16. ``a`` is the binary64 gradient, quantised here."""
    q = quantize(a).ravel()
    if count == 0:
        return 0.0, 0, 0
    positive = q[q > 0]
    if count >= positive.size:
        return math.inf, 0, 0
    smallest = int(positive.min())
    exponent = 0
    while (smallest << exponent) < FIXED_ONE:
        exponent += 1
    lo, hi = 0, 1 << exponent
    target = count * FIXED_ONE
    mid = hi
    for it in range(1, iterations + 1):
        mid = (lo + hi) >> 1
        expected = int(np.minimum(q * np.uint64(mid), np.uint64(FIXED_ONE)).sum(dtype=np.uint64))
        if abs(expected - target) <= FIXED_ONE // 2:
            return mid / GRADIENT_SCALE, it, mid
        if expected < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1:
            return mid / GRADIENT_SCALE, it, mid
    return mid / GRADIENT_SCALE, iterations, mid


def probabilities_fixed(a: np.typing.ArrayLike, count: int, tau: float,
                        multiplier: int) -> np.typing.NDArray[np.uint64]:
    """Q32 probabilities min(m * a_q, 2^32), or the degenerate case of docs/kernel.md §4."""
    q = quantize(a).ravel()
    if math.isinf(tau):
        positive = q > 0
        nnz = int(positive.sum())
        zero_p = ((count - nnz) << 32) // (q.size - nnz) if q.size > nnz else 0
        return np.where(positive, np.uint64(FIXED_ONE), np.uint64(zero_p))
    return np.minimum(q * np.uint64(multiplier), np.uint64(FIXED_ONE))
