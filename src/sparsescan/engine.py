"""Which engine runs the kernels: the compiled Rust build (``sparsescan._native``) or the numpy
reference (``sampling/kernel/``, the reconstructors' numpy cores). Both give the same results bit
for bit.

The compiled module is imported here, once, when sparsescan is imported, and its
``ABI_VERSION`` (``native/python/src/lib.rs``) must equal :data:`ABI_VERSION`: a build left over
from an older source fails the import with :class:`StaleKernelError`, naming the rebuild command,
instead of misbehaving in the middle of a frame. Every module asks :func:`resolve_engine` for an
engine name and :func:`native_kernel` for the module; none imports ``_native`` itself. It imports
nothing but the kernel, so that ``sparsescan --version`` can say which engine runs at no cost.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from types import ModuleType
from typing import Any

#: The engines an ``engine=`` option takes (None picks "native" when it is built).
ENGINES = ("native", "numpy")

#: The interface version this source expects of ``sparsescan._native`` (its ``ABI_VERSION``).
ABI_VERSION = 6

#: How to rebuild the compiled kernel from this source.
REBUILD_COMMAND = "pip install -e . (from the source tree; `make` does it too)"


class StaleKernelError(ImportError):
    """The compiled kernel was built from another version of the source than the Python code."""


def _load_kernel() -> ModuleType | None:
    try:
        from . import _native
    except ImportError:  # not built: the numpy engine runs everything
        return None
    found = getattr(_native, "ABI_VERSION", None)
    if found != ABI_VERSION:
        location = getattr(_native, "__file__", "sparsescan._native")
        raise StaleKernelError(
            f"the compiled kernel {location} is a stale build: its ABI version is {found}, this source needs "
            f"{ABI_VERSION}. Rebuild it: {REBUILD_COMMAND}; or delete {os.path.basename(str(location))} to run on "
            "the numpy engine")
    return _native


_KERNEL = _load_kernel()


def native_available() -> bool:
    """Whether the compiled kernel ``sparsescan._native`` is built (and matches this source).

    Returns
    -------
    bool
        True when ``engine="native"`` can run.
    """
    return _KERNEL is not None


def native_kernel() -> ModuleType:
    """The compiled kernel ``sparsescan._native``, for an engine :func:`resolve_engine` made "native".

    Returns
    -------
    module
        ``sparsescan._native``.

    Raises
    ------
    RuntimeError
        When it is not built.
    """
    if _KERNEL is None:
        raise RuntimeError(f"sparsescan._native is not built; rebuild it ({REBUILD_COMMAND}) or pass engine='numpy'")
    return _KERNEL


def native_function(name: str) -> Callable[..., Any] | None:
    """The compiled kernel's function ``name`` when the kernel is built, else None (the caller's
    numpy reference runs).

    Parameters
    ----------
    name : str
        A function of ``sparsescan._native`` (``sparsescan/_native.pyi``).

    Returns
    -------
    callable or None
        The function.
    """
    return None if _KERNEL is None else getattr(_KERNEL, name)


def resolve_engine(engine: str | None) -> str:
    """The engine to run: None picks "native" when it is built, else "numpy".

    Parameters
    ----------
    engine : {"native", "numpy"} or None
        What was asked for.

    Returns
    -------
    str
        "native" or "numpy".

    Raises
    ------
    ValueError
        Another name.
    RuntimeError
        "native" when the kernel is not built.
    """
    if engine is None:
        return "numpy" if _KERNEL is None else "native"
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(repr(name) for name in ENGINES)}; got {engine!r}")
    if engine == "native" and _KERNEL is None:
        raise RuntimeError(f"engine='native' was asked for but sparsescan._native is not built; rebuild it "
                           f"({REBUILD_COMMAND}) or pass engine='numpy'")
    return engine


__all__ = ["ABI_VERSION", "ENGINES", "REBUILD_COMMAND", "StaleKernelError", "native_available", "native_function",
           "native_kernel", "resolve_engine"]
