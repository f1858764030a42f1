"""The memory-space model of Sec. III-B and IV-E: G(xi, n, S) and the largest xi for a memory.

For an image of N pixels with n bits per sample:

- uniform grid, eq. 20:      G = n xi N                 -> xi <= chi               (eq. 21)
- irregular pattern, eq. 15: G = n xi N + N             -> xi <= chi - 1/n         (eq. 17, 19)
  (random, oracle [12] and two-stage [13] sampling all store the N-bit map)
- k-NN expanding, eq. 31:    G = n xi N + alpha xi N    -> xi <= chi n / (n + alpha) (eq. 32)
- temporal plan (beyond the paper): G = n xi N             -> xi <= chi
  (the receiver rebuilds the plan from its previous decoded frame and the pose, so the pattern
  costs no bits; a first frame, a lost pose or a scene cut is the k-NN sampler's frame, with its G)

where chi = C / (n N) is the target compression ratio (eq. 18). A method whose largest xi is not
positive is infeasible ("N/A" in Table IV).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from ._validate import check_choice, check_fraction, check_int_range, check_positive_int, check_positive_real
from .limits import MAX_IMAGE_PIXELS

#: The memory models (storage families) of eq. 20, 15 and 31.
MEMORY_MODELS = ("grid", "irregular", "knn", "temporal")
#: Sampler name -> memory model. Filled by the sampler registry (``sparsescan.sampling.registry``),
#: which holds the fact; importing any part of sparsescan imports it first.
_SAMPLER_MODELS: dict[str, str] = {}


def register_memory_model(sampler: str, model: str) -> None:
    """Record that ``sampler`` stores its pattern under ``model`` (called by the sampler registry).

    Parameters
    ----------
    sampler
        The sampler's registry name.
    model
        One of :data:`MEMORY_MODELS`.

    Raises
    ------
    ValueError
        An unknown model.
    """
    if model not in MEMORY_MODELS:
        raise ValueError(f"model must be one of {MEMORY_MODELS}; got {model!r}")
    _SAMPLER_MODELS[sampler] = model


def methods() -> tuple[str, ...]:
    """Every name ``budget`` accepts: the memory models and the registered samplers."""
    return MEMORY_MODELS + tuple(name for name in _SAMPLER_MODELS if name not in MEMORY_MODELS)


MAX_BITS = 32
#: The k of the k-NN expansion (Fig. 3): 4 neighbours (square, diamond) or 8.
KNN_KS = (4, 8)


def eta_for(alpha: float, k: int) -> float:
    """eta = (1 - alpha) / (k alpha) (eq. 29): the share of the pilot's M_alpha representatives
    the k-NN sampler selects.

    Parameters
    ----------
    alpha : float
        The pilot share of the budget.
    k : int
        Neighbours each representative expands to.

    Returns
    -------
    float
        eta.
    """
    return (1.0 - alpha) / (k * alpha)


def smallest_feasible_alpha(k: int) -> float:
    """The smallest alpha with eta <= 1 (eq. 29): 1 / (1 + k).

    Parameters
    ----------
    k : int
        Neighbours each representative expands to.

    Returns
    -------
    float
        1 / (1 + k).
    """
    return 1.0 / (1.0 + k)


def check_alpha(alpha: object, k: object = 4) -> float:
    """The k-NN pilot share alpha: in (0, 1) with eta = (1 - alpha) / (k alpha) <= 1 (eq. 29).

    The one feasibility rule of alpha: the k-NN samplers' records and :func:`budget` both apply
    it, so a budget never returns a ratio that the sampler with the same ``k`` then refuses.

    Parameters
    ----------
    alpha
        The value to check.
    k
        Neighbours each representative expands to: 4 or 8.

    Returns
    -------
    float
        ``alpha``.

    Raises
    ------
    TypeError
        ``alpha`` not a real number.
    ValueError
        ``alpha`` outside (0, 1) or below 1 / (1 + k), where eta of eq. 29 would exceed every
        representative; ``k`` not 4 or 8.
    """
    check_choice(k, name="k", choices=KNN_KS)
    alpha = check_fraction(alpha, name="alpha")
    eta = eta_for(alpha, k)  # type: ignore[arg-type]
    if eta > 1.0:
        raise ValueError(
            f"alpha={alpha:g} with k={k} needs eta = (1 - alpha) / (k alpha) = {eta:.4g} > 1 of the "
            f"representatives (eq. 29), which is infeasible; the smallest feasible alpha for k={k} "
            f"is 1/(1+k) = {smallest_feasible_alpha(k):.4g}")  # type: ignore[arg-type]
    return alpha


def check_bits(bits: object) -> int:
    """Bits per sample n: an integer in [1, 32].

    Parameters
    ----------
    bits
        The value to check.

    Returns
    -------
    int
        ``bits``.

    Raises
    ------
    ValueError
        Not an integer in [1, 32].
    """
    return check_int_range(bits, name="bits (bits per sample n)", low=1, high=MAX_BITS)


def check_size(size: object) -> int:
    """N, the pixels of an image: an integer in [1, MAX_IMAGE_PIXELS] (:mod:`sparsescan.limits`).

    Parameters
    ----------
    size
        The value to check.

    Returns
    -------
    int
        ``size``.

    Raises
    ------
    TypeError
        Not an integer.
    ValueError
        Below 1 or over the image limit.
    """
    size = check_positive_int(size, name="size")
    if size > MAX_IMAGE_PIXELS:
        digits = len(str(size))
        shown = size if digits <= 24 else f"a {digits}-digit number"
        raise ValueError(f"size (the number of pixels N) must be at most {MAX_IMAGE_PIXELS}, the largest image "
                         f"sparsescan accepts (sparsescan.limits); got {shown}")
    return size


def memory_model_of(method: str) -> str:
    """The memory model of ``method``: a sampler name or a model name itself.

    Parameters
    ----------
    method
        A registered sampler or one of :data:`MEMORY_MODELS`.

    Returns
    -------
    str
        "grid", "irregular" or "knn".

    Raises
    ------
    ValueError
        A name that is neither.
    """
    if method in MEMORY_MODELS:
        return method
    try:
        return _SAMPLER_MODELS[method]
    except (KeyError, TypeError):
        raise ValueError(f"method must be one of {', '.join(methods())}; got {method!r}") from None


def memory_bits(method: str, ratio: float, *, bits: int = 8, size: int, alpha: float = 0.5, k: int = 4) -> float:
    """G(xi, n, S) in bits for ``size`` = N pixels (eq. 15, 20, 31).

    Parameters
    ----------
    method
        A sampler name (its registry entry's memory model) or a model: "grid", "irregular", "knn".
    ratio
        The sampling ratio xi, in (0, 1].
    bits
        Bits per sample n, 1..32.
    size
        N, the image's pixels.
    alpha
        The k-NN pilot share (the "knn" model only), feasible for ``k`` (:func:`check_alpha`).
    k
        The k-NN sampler's k, 4 or 8 (the "knn" model only).

    Returns
    -------
    float
        n xi N, plus N for an irregular pattern's map, plus alpha xi N for the k-NN S_eta bitmap.

    Raises
    ------
    ValueError
        An unknown method, or a parameter outside the range above (the message names it).
    """
    cls = memory_model_of(method)
    ratio = check_fraction(ratio, name="ratio", closed_high=True)
    bits = check_bits(bits)
    size = check_size(size)
    samples = bits * ratio * size
    if cls in ("grid", "temporal"):
        return samples
    if cls == "irregular":
        return samples + size
    alpha = check_alpha(alpha, k)
    return samples + alpha * ratio * size


def max_ratio(method: str, chi: float, *, bits: int = 8, alpha: float = 0.5, k: int = 4) -> float | None:
    """The largest xi whose G fits C = chi n N (eq. 21, 17, 32).

    Parameters
    ----------
    method
        A sampler name or a memory model ("grid", "irregular", "knn").
    chi
        The compression ratio C / (n N), > 0.
    bits
        Bits per sample n, 1..32.
    alpha
        The k-NN pilot share (the "knn" model only), feasible for ``k`` (:func:`check_alpha`).
    k
        The k-NN sampler's k, 4 or 8 (the "knn" model only).

    Returns
    -------
    float or None
        xi, at most 1; None where no xi fits (an irregular pattern with chi <= 1/n).

    Raises
    ------
    ValueError
        An unknown method or a parameter out of range.
    """
    cls = memory_model_of(method)
    chi = check_positive_real(chi, name="chi")
    bits = check_bits(bits)
    if cls in ("grid", "temporal"):
        xi = chi
    elif cls == "irregular":
        xi = chi - 1.0 / bits
    else:
        alpha = check_alpha(alpha, k)
        xi = chi * bits / (bits + alpha)
    if xi <= 0.0:
        return None
    return min(xi, 1.0)


def compression_ratio(capacity_bits: float, *, bits: int = 8, size: int) -> float:
    """chi = C / (n N) (eq. 18).

    Parameters
    ----------
    capacity_bits
        The memory C in bits, > 0.
    bits
        Bits per sample n, 1..32.
    size
        N, the image's pixels.

    Returns
    -------
    float
        The compression ratio chi.
    """
    capacity_bits = check_positive_real(capacity_bits, name="capacity_bits")
    return capacity_bits / (check_bits(bits) * check_size(size))


def require_ratio(method: str, chi: float, *, bits: int = 8, alpha: float = 0.5, k: int = 4) -> float:
    """Like :func:`max_ratio`, but an infeasible budget is an error.

    Parameters
    ----------
    method, chi, bits, alpha, k
        As for :func:`max_ratio`.

    Returns
    -------
    float
        The largest affordable xi.

    Raises
    ------
    ValueError
        Where no xi fits, saying why (the N-bit map alone needs chi > 1/n).
    """
    xi = max_ratio(method, chi, bits=bits, alpha=alpha, k=k)
    if xi is None:
        raise ValueError(
            f"chi={chi:g} is infeasible for {method!r} with n={bits} bits: its N-bit pattern map "
            f"alone needs chi > 1/n = {1.0 / bits:.4g} (eq. 17)")
    return xi


@dataclass(frozen=True)
class Budget:
    """The memory budget of one method at one compression ratio."""

    method: str
    chi: float
    bits: int
    alpha: float
    ratio: float | None
    size: int | None = None
    k: int = 4

    @property
    def feasible(self) -> bool:
        return self.ratio is not None

    @property
    def capacity_bits(self) -> float | None:
        return None if self.size is None else self.chi * self.bits * self.size

    @property
    def memory_bits(self) -> float | None:
        if self.size is None or self.ratio is None:
            return None
        return memory_bits(self.method, self.ratio, bits=self.bits, size=self.size, alpha=self.alpha, k=self.k)


def budget(method: str, *, chi: float | None = None, capacity_bits: float | None = None, bits: int = 8,
           size: int | None = None, alpha: float = 0.5, k: int = 4) -> Budget:
    """The largest sampling ratio ``method`` can afford in a memory of ``chi`` (or ``capacity_bits``
    for an image of ``size`` pixels).

    >>> budget("knn", chi=0.25).ratio    # Table IV: 23.53 %
    0.23529411764705882

    Parameters
    ----------
    method
        A sampler name or a memory model ("grid", "irregular", "knn").
    chi
        The compression ratio C / (n N); give it or ``capacity_bits``, not both.
    capacity_bits
        The memory C in bits; needs ``size``.
    bits
        Bits per sample n, 1..32.
    size
        N, the image's pixels (optional with ``chi``: then the budget also reports bits).
    alpha
        The k-NN pilot share (the "knn" model only): feasible for ``k``, as the sampler requires
        (:func:`check_alpha`; ``alpha=0.15`` needs ``k=8``).
    k
        The k-NN sampler's k, 4 (its default) or 8 (the "knn" model only).

    Returns
    -------
    Budget
        The method, chi, n, alpha and the affordable ratio (None where infeasible).

    Raises
    ------
    ValueError
        Both or neither of ``chi`` and ``capacity_bits``, ``capacity_bits`` without ``size``, or a
        parameter out of range.
    """
    if (chi is None) == (capacity_bits is None):
        raise ValueError("give exactly one of chi (compression ratio) or capacity_bits")
    if capacity_bits is not None:
        if size is None:
            raise ValueError("capacity_bits needs size (the number of pixels N)")
        chi = compression_ratio(capacity_bits, bits=bits, size=size)
    assert chi is not None  # exactly one of chi and capacity_bits was given, and capacity_bits made chi
    if size is not None:
        size = check_size(size)
    ratio = max_ratio(method, chi, bits=bits, alpha=alpha, k=k)
    return Budget(method=method, chi=float(chi), bits=check_bits(bits), alpha=float(alpha), ratio=ratio, size=size,
                  k=int(k))


def budget_table(chis: Sequence[float], *, bits: int = 8, alpha: float = 0.5, k: int = 4,
                 methods: Iterable[str] = ("grid", "oracle", "twostage", "knn")) -> list[dict[str, Any]]:
    """Table IV: one row per method, xi for each chi (None where infeasible).

    Parameters
    ----------
    chis
        The compression ratios, one column each.
    bits, alpha, k
        As for :func:`max_ratio`.
    methods
        The rows: sampler names or memory models.

    Returns
    -------
    list of dict
        ``{"method": name, "ratios": [xi or None per chi]}`` per method.
    """
    rows = []
    for method in methods:
        rows.append({"method": method,
                     "ratios": [max_ratio(method, chi, bits=bits, alpha=alpha, k=k) for chi in chis]})
    return rows


def format_percent(value: float | None, digits: int = 2) -> str:
    """A ratio as the paper prints it: 0.2353 -> "23.53%", None -> "N/A".

    Parameters
    ----------
    value
        The ratio, or None for an infeasible budget.
    digits
        Decimals at most (trailing zeros are dropped).

    Returns
    -------
    str
        The percentage.
    """
    if value is None:
        return "N/A"
    text = f"{100 * value:.{digits}f}".rstrip("0").rstrip(".")
    return f"{text}%"


__all__ = ["MEMORY_MODELS", "memory_bits", "max_ratio", "memory_model_of", "methods", "require_ratio",
           "compression_ratio", "budget", "Budget", "budget_table", "check_bits", "format_percent",
           "register_memory_model", "check_alpha", "check_size", "eta_for", "smallest_feasible_alpha", "KNN_KS"]

