"""Argument checks shared by every public function.

Each check raises ``ValueError`` (or ``TypeError`` for a wrong type) naming the parameter and what
is allowed, so that bad input never surfaces as a traceback from deep inside numpy.
"""

from __future__ import annotations

import math
import numbers
import os
import sys
import warnings
from collections.abc import Iterable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

RngLike = np.random.Generator | int | None

_T = TypeVar("_T")


_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def warn_at_caller(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` pointed at the first frame outside the sparsescan package: the user's
    line that called into the library, however deep inside it the warning is raised (a fixed
    ``stacklevel`` is right for one call path only)."""
    frame, level = sys._getframe(1), 2
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_PACKAGE_DIR):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, category, stacklevel=level)


def check_fraction(value: object, *, name: str, closed_low: bool = False, closed_high: bool = False) -> float:
    """A real number inside (0, 1), with either end closed on request."""
    # The exact-type test first: the ABC check is slow, and this runs on every sample().
    if type(value) is not float and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
        raise TypeError(f"{name} must be a real number in {_interval(closed_low, closed_high)}; "
                        f"got {short_repr(value)}")
    value = _as_float(value)
    low_ok = value >= 0.0 if closed_low else value > 0.0
    high_ok = value <= 1.0 if closed_high else value < 1.0
    if not (math.isfinite(value) and low_ok and high_ok):
        raise ValueError(f"{name} must be in {_interval(closed_low, closed_high)}; got {short_repr(value)}")
    return value


def _as_float(value: Any) -> float:
    """``float(value)``, inf for a number past the largest float (an int of 400 digits)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _interval(closed_low: bool, closed_high: bool) -> str:
    return f"{'[' if closed_low else '('}0, 1{']' if closed_high else ')'}"


def check_int_range(value: object, *, name: str, low: int, high: int) -> int:
    """An integer (not a bool) in [low, high], as an int."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not low <= int(value) <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}]; got {short_repr(value)}")
    return int(value)


def check_positive_int(value: object, *, name: str, minimum: int = 1, maximum: int | None = None) -> int:
    """An integer (not a bool) >= ``minimum`` and, when given, <= ``maximum`` (a limit of
    :mod:`sparsescan.limits` for a count that sets work)."""
    allowed = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
    if type(value) is not int and (isinstance(value, bool) or not isinstance(value, numbers.Integral)):
        raise TypeError(f"{name} must be an integer {allowed}; got {short_repr(value)}")
    if int(value) < minimum or (maximum is not None and int(value) > maximum):
        raise ValueError(f"{name} must be an integer {allowed}; got {short_repr(value)}")
    return int(value)


def short_repr(value: object, *, limit: int = 40) -> str:
    """``repr(value)`` for an error message, cut past ``limit`` characters (a 1,000-digit Decimal
    or a 5,000-character name is not repeated whole)."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 -- a hostile __repr__ must not replace the real error
        return f"<{type(value).__name__}>"
    return text if len(text) <= limit else f"{text[:limit // 2]}...({len(text)} characters)"


def check_positive_real(value: object, *, name: str, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number {'>=' if allow_zero else '>'} 0; got {short_repr(value)}")
    value = _as_float(value)
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ValueError(f"{name} must be a finite real number {'>=' if allow_zero else '>'} 0; "
                         f"got {short_repr(value)}")
    return value


def check_choice(value: _T, *, name: str, choices: Iterable[object]) -> _T:
    allowed_values = tuple(choices)
    if value not in allowed_values:
        allowed = ", ".join(repr(c) for c in allowed_values)
        raise ValueError(f"{name} must be one of {allowed}; got {short_repr(value)}")
    return value


def check_depth_array(array: ArrayLike, *, name: str, allow_nan: bool = True) -> NDArray[np.float64]:
    """A real 2-D array converted to float64. NaN marks unknown pixels; inf is refused."""
    try:
        arr = np.asarray(array)
    except Exception as exc:  # pragma: no cover - exotic objects
        raise TypeError(f"{name} must be array-like; got {type(array).__name__}") from exc
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise TypeError(f"{name} must hold real numbers; got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name} must hold real numbers; got complex dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (H, W); got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty; got shape {arr.shape}")
    arr = arr.astype(np.float64)
    if np.isinf(arr).any():
        raise ValueError(f"{name} contains inf; mark unknown pixels with NaN instead")
    if not allow_nan and np.isnan(arr).any():
        raise ValueError(f"{name} contains NaN")
    return arr


def add_entry(table: dict[str, _T], entry: object, *, kind: type[_T], what: str) -> _T:
    """Add ``entry`` (a ``kind`` with a ``name``) to a registry ``table``, refusing another type
    (TypeError) or a name already taken (ValueError); ``what`` names the entry in messages."""
    if not isinstance(entry, kind):
        raise TypeError(f"entry must be a {kind.__name__}; got {type(entry).__name__}")
    name = entry.name  # type: ignore[attr-defined]  # every registry entry is named
    if name in table:
        raise ValueError(f"a {what} named {name!r} is already registered")
    table[name] = entry
    return entry


def check_rng(rng: RngLike) -> RngLike:
    """``rng`` itself when it is a numpy Generator, a non-negative int seed or None; else a TypeError
    (also where it would go unused: a deterministic sampler refuses a bad one as a random one does)."""
    if rng is None or isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, bool) or not isinstance(rng, numbers.Integral) or rng < 0:
        raise TypeError(f"rng must be a numpy Generator, a non-negative int seed or None; got {rng!r}")
    return rng


def make_rng(rng: RngLike) -> np.random.Generator:
    """A numpy Generator from a Generator, an int seed or None (fresh entropy)."""
    rng = check_rng(rng)
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng() if rng is None else np.random.default_rng(int(rng))


def seed_from_rng(rng: RngLike) -> int:
    """A 64-bit seed for the small documented PRNG shared with the native kernel.

    An int seed is used as it is (so that both engines see the same stream); a Generator or None
    draws one.
    """
    if type(rng) is int or (isinstance(rng, numbers.Integral) and not isinstance(rng, bool)):
        if rng < 0 or rng >= 2**64:
            raise ValueError(f"rng seed must be in [0, 2**64); got {rng!r}")
        return int(rng)
    return int(make_rng(rng).integers(0, 2**63, dtype=np.int64))


def check_flat_indices(indices: ArrayLike, *, size: int, name: str = "indices") -> NDArray[np.int64]:
    """A fresh int64 1-D array of flat indices ``row * W + col`` inside [0, size)."""
    idx = np.asarray(indices)
    if idx.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of flat indices; got shape {idx.shape}")
    if idx.size and idx.dtype.kind not in "iu":  # signed or unsigned integers
        raise TypeError(f"{name} must be integers; got dtype {idx.dtype}")
    # A list or tuple was converted into a new array already; anything else may be the caller's memory.
    fresh = isinstance(indices, (list, tuple)) and idx.dtype == np.int64
    idx = idx if fresh else idx.astype(np.int64, copy=True)
    # One pass for both ends: read as unsigned, a negative index is at least 2**63.
    if idx.size and idx.view(np.uint64).max() >= size:
        bad = idx[(idx < 0) | (idx >= size)][0]
        raise ValueError(f"{name} must be in [0, {size}); got {bad}")
    return idx
