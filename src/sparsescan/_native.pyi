"""Type stub of the compiled kernel ``sparsescan._native`` (native/python/src/lib.rs).

Every function and class the PyO3 module exports, with the keyword names of its
``#[pyo3(signature = ...)]``. Array inputs are converted by the binding (``AllowTypeChange``),
so they take anything numpy can turn into an array of the right dtype. Checked against the
built module with ``python -m mypy.stubtest sparsescan._native``; its one report, ``edge``'s
default shown as ``...``, is PyO3 not rendering ``Some(0.01)`` in the text signature (the
default is 0.01).
"""

from typing import Final, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "grid_positions",
    "gradient_magnitude",
    "solve_tau",
    "select_representatives",
    "splitmix64_uniform",
    "expand_representatives",
    "refine_knn",
    "stream_refine",
    "Streamer",
    "biharmonic_fill",
    "harmonic_fill",
    "morphological_fill",
    "l1_tv2_step",
    "sensor_measure",
    "hidden_returns",
    "instruction_sets",
    "instruction_set",
    "use_instruction_set",
    "ABI_VERSION",
    "SHAPES",
    "SOLVERS",
    "DRAWS",
]

#: The interface version; sparsescan.engine.ABI_VERSION must equal it (a stale build fails at import).
ABI_VERSION: Final[int]
SHAPES: Final[tuple[str, str, str]]
SOLVERS: Final[tuple[str, str, str]]
DRAWS: Final[tuple[str, str]]

def grid_positions(length: int, ratio: float) -> NDArray[np.int64]: ...
def instruction_sets() -> list[str]:
    """The variants of the kernel's computations this processor runs, the widest first ("x86-64-v4",
    "x86-64-v3", "baseline"; "baseline" alone off x86-64). All give the same bits."""
def instruction_set() -> str:
    """The variant the kernel's computations run now (the widest, unless chosen): the refinement's
    stages and the reconstructors' cores (morphological, biharmonic, harmonic, L1-TV2, visibility)."""
def use_instruction_set(name: str) -> str:
    """Run them with ``name`` (one of instruction_sets()) from now on, in every thread; returns
    the variant used before. For benchmarks and tests that compare the variants."""
def gradient_magnitude(x: ArrayLike) -> NDArray[np.float64]: ...
def solve_tau(a: ArrayLike, count: int, *, solver: str = "exact", iterations: int = 64) -> tuple[float, int]: ...
def select_representatives(
    a: ArrayLike,
    count: int,
    *,
    draw: str = "random",
    seed: int | None = None,
    solver: str = "exact",
    iterations: int = 64,
) -> tuple[NDArray[np.bool_], float, int]: ...
def splitmix64_uniform(seed: int, n: int) -> NDArray[np.float64]: ...
def expand_representatives(
    selected: ArrayLike,
    rows: ArrayLike,
    cols: ArrayLike,
    neighbourhood: str,
    size: tuple[int, int],
) -> NDArray[np.int64]: ...
def refine_knn(
    x1: ArrayLike,
    rows: ArrayLike,
    cols: ArrayLike,
    height: int,
    width: int,
    *,
    count: int,
    neighbourhood: str = "square",
    draw: str = "random",
    seed: int | None = None,
    solver: str = "exact",
    iterations: int = 64,
    into: tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.int64] | int, float, int]: ...
def stream_refine(
    x1: ArrayLike,
    rows: ArrayLike,
    cols: ArrayLike,
    height: int,
    width: int,
    *,
    count: int,
    neighbourhood: str = "square",
    seed: int | None = None,
    tau: float | None = None,
) -> tuple[NDArray[np.bool_], NDArray[np.int64], float]: ...
def biharmonic_fill(
    indices: ArrayLike,
    values: ArrayLike,
    size: tuple[int, int],
    *,
    iterations: int = 10,
    edge: float | None = 0.01,
) -> tuple[NDArray[np.float64], int, float]: ...
def harmonic_fill(
    indices: ArrayLike,
    values: ArrayLike,
    size: tuple[int, int],
    *,
    start: ArrayLike | None = None,
    tolerance: float = 1e-5,
    max_iterations: int = 100,
) -> tuple[NDArray[np.float64], int, float]: ...
def morphological_fill(
    indices: ArrayLike,
    values: ArrayLike,
    size: tuple[int, int],
    *,
    extrapolate: bool = True,
    blur: bool = True,
    near_far: bool = False,
) -> NDArray[np.float64]: ...
def l1_tv2_step(
    z: NDArray[np.float32],
    dual: list[NDArray[np.float32]],
    indices: NDArray[np.uint32],
    low: NDArray[np.float32],
    high: NDArray[np.float32],
    *,
    sigma: float,
    tau: float,
) -> tuple[float, float]: ...
def sensor_measure(
    indices: NDArray[np.int64],
    depth: NDArray[np.float64],
    measured: NDArray[np.bool_],
    record_indices: NDArray[np.int64],
    record_values: NDArray[np.float64],
    start: int,
) -> bool: ...
@final
class Streamer:
    """The streaming refinement one pilot row at a time (the kernel's ``Streamer``)."""

    def __new__(
        cls,
        rows: ArrayLike,
        cols: ArrayLike,
        height: int,
        width: int,
        *,
        count: int,
        neighbourhood: str = "square",
        seed: int | None = None,
        tau: float | None = None,
    ) -> Streamer: ...
    def push_row(self, values: ArrayLike) -> NDArray[np.int64]: ...
    def finish(self) -> NDArray[np.int64]: ...
    @property
    def rows_pushed(self) -> int: ...
    @property
    def tau(self) -> float | None: ...
    @property
    def expected(self) -> float | None: ...
    @property
    def selected(self) -> NDArray[np.bool_] | None: ...

def hidden_returns(depth: ArrayLike, *, reach: int, tolerance: float, tolerance_m: float) -> NDArray[np.bool_]: ...
