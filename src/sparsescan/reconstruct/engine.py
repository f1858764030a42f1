"""Which engine runs a reconstructor's core: a function of the Rust kernel (``sparsescan._native``)
or its numpy reference. Each reconstructor that has both imports its kernel function when the
extension is built (an older build may lack it) and resolves its ``engine`` option here."""

from __future__ import annotations

from collections.abc import Callable

from .._validate import check_choice

ENGINES = ("native", "numpy")


def choose_engine(engine: str | None, kernel: Callable | None, *, name: str) -> str:
    """``engine`` checked: None picks "native" when ``kernel`` (the extension's function ``name``)
    is there, else "numpy"; "native" without it is a RuntimeError saying how to get it."""
    if engine is None:
        return "numpy" if kernel is None else "native"
    check_choice(engine, name="engine", choices=ENGINES)
    if engine == "native" and kernel is None:
        raise RuntimeError(f"engine='native' was asked for but sparsescan._native has no {name}; "
                           "reinstall the package (pip install -e .) or pass engine='numpy'")
    return engine
