"""Which engine runs the kernel: the native Rust build (``sparsescan._native``) or its numpy
reference (``sampling/kernel/``). Both give bit-identical patterns for the same seed."""

from __future__ import annotations

import functools
from types import ModuleType

from .._validate import check_choice

ENGINES = ("numpy", "native")


@functools.cache
def _imported_kernel() -> ModuleType | None:
    # Looked up once: an import statement costs microseconds on every frame of a loop.
    try:
        from .. import _native
    except ImportError:
        return None
    return _native


def native_available() -> bool:
    """Whether the compiled kernel ``sparsescan._native`` can be imported."""
    return _imported_kernel() is not None


def native_kernel() -> ModuleType:
    """The compiled kernel ``sparsescan._native`` (for ``engine="native"``, resolved before)."""
    kernel = _imported_kernel()
    if kernel is None:
        raise RuntimeError("sparsescan._native is not built; reinstall the package (pip install -e .) "
                           "or pass engine='numpy'")
    return kernel


def resolve_engine(engine: str | None) -> str:
    """None picks the native kernel when it is built, else the numpy reference."""
    if engine is None:
        return "native" if _imported_kernel() is not None else "numpy"
    check_choice(engine, name="engine", choices=ENGINES)
    if engine == "native" and not native_available():
        raise RuntimeError("engine='native' was asked for but sparsescan._native is not built; "
                           "reinstall the package (pip install -e .) or pass engine='numpy'")
    return engine
