"""Every instruction-set variant of the kernel's refinement (native/python/src/isa.rs) gives the
numpy reference's bits: the wide variants only compile the same code for more lanes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan import _native
from sparsescan.sampling.kernel import draw as kernel_draw
from sparsescan.sampling.kernel import gradient, pipeline
from sparsescan.sampling.kernel import tau as kernel_tau
from sparsescan.sampling.kernel.grid import grid_positions

SETS = _native.instruction_sets()


@pytest.fixture
def restore_instruction_set():
    chosen = _native.instruction_set()
    yield
    _native.use_instruction_set(chosen)


def test_the_baseline_is_always_there_and_the_widest_runs_by_default():
    assert SETS[-1] == "baseline"
    assert set(SETS) <= {"x86-64-v4", "x86-64-v3", "baseline"}
    # Widest first: v4 implies v3 (its features are a superset).
    assert SETS == [name for name in ("x86-64-v4", "x86-64-v3", "baseline") if name in SETS]
    assert "x86-64-v4" not in SETS or "x86-64-v3" in SETS


def test_choosing_a_set_returns_the_previous_one(restore_instruction_set):
    first = _native.instruction_set()
    assert _native.use_instruction_set("baseline") == first
    assert _native.instruction_set() == "baseline"
    assert _native.use_instruction_set(SETS[0]) == "baseline"
    assert _native.instruction_set() == SETS[0]


@pytest.mark.parametrize("name", ["avx2", "", "x86-64-v5", "BASELINE"])
def test_an_unknown_or_unsupported_set_is_refused_naming_the_choices(name, restore_instruction_set):
    before = _native.instruction_set()
    with pytest.raises(ValueError, match="instruction sets this processor runs.*baseline"):
        _native.use_instruction_set(name)
    assert _native.instruction_set() == before


def _under_each_set(call):
    """``call()`` under every variant, the chosen one restored after: the results by set."""
    chosen = _native.instruction_set()
    try:
        results = {}
        for name in SETS:
            _native.use_instruction_set(name)
            results[name] = call()
        return results
    finally:
        _native.use_instruction_set(chosen)


def _same(a, b) -> bool:
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    return a == b or (a != a and b != b)  # NaN results compare as the same


def _pilot(rng, rows, cols, levels, unknown):
    x1 = rng.uniform(0, 1, (rows.size, cols.size))
    if levels:
        x1 = np.floor(x1 * levels) / levels  # flat patches and ties
    x1[rng.uniform(size=x1.shape) < unknown] = np.nan
    return x1


@settings(max_examples=30, deadline=None)
@given(height=st.integers(8, 400), width=st.integers(8, 400), ratio=st.floats(0.05, 0.45),
       levels=st.sampled_from([0, 2, 9]), unknown=st.sampled_from([0.0, 0.03]), fraction=st.floats(0.0, 1.0),
       seed=st.integers(0, 2**64 - 1), neighbourhood=st.sampled_from(["square", "diamond", "8nn"]),
       draw=st.sampled_from(["random", "deterministic"]), solver=st.sampled_from(["exact", "bisection", "fixed"]),
       data_seed=st.integers(0, 2**32 - 1))
def test_every_variant_refines_as_the_numpy_reference(height, width, ratio, levels, unknown, fraction, seed,
                                                      neighbourhood, draw, solver, data_seed):
    rows, cols = grid_positions(height, ratio), grid_positions(width, ratio)
    if rows.size < 2 or cols.size < 2:
        return
    x1 = _pilot(np.random.default_rng(data_seed), rows, cols, levels, unknown)
    options = dict(count=int(fraction * x1.size), neighbourhood=neighbourhood, draw=draw, seed=seed, solver=solver,
                   iterations=64)
    try:
        expected = pipeline.refine_knn(x1, rows, cols, height, width, **options)
    except ValueError:
        return  # refused by the reference (a gradient the solver cannot weigh): test_native's case
    results = _under_each_set(lambda: _native.refine_knn(x1, rows, cols, height, width, **options))
    for name, (selected, s2, tau, used) in results.items():
        assert np.array_equal(selected, expected[0]), name
        assert np.array_equal(s2, expected[1]), name
        assert (tau, used) == tuple(expected[2:]), name


@settings(max_examples=30, deadline=None)
@given(size=st.integers(1, 20000), spread=st.floats(0.0, 12.0), flat=st.floats(0.0, 0.6),
       fraction=st.floats(0.0, 1.0), seed=st.integers(0, 2**64 - 1),
       draw=st.sampled_from(["random", "deterministic"]), solver=st.sampled_from(["exact", "bisection", "fixed"]),
       data_seed=st.integers(0, 2**32 - 1))
def test_every_variant_selects_as_the_numpy_reference(size, spread, flat, fraction, seed, draw, solver, data_seed):
    # Gradients spanning decades (the exact solver's bracket and its fallback, the draw's
    # saturated and tiny probabilities) and flat shares (the draw's skipped bytes).
    rng = np.random.default_rng(data_seed)
    a = 10.0 ** (-spread * rng.uniform(size=size))
    a[rng.uniform(size=size) < flat] = 0.0
    count = int(fraction * size)
    options = dict(draw=draw, seed=seed, solver=solver, iterations=64)
    try:
        expected = kernel_draw.select_representatives(a, count, **options)
    except ValueError:
        return
    results = _under_each_set(lambda: _native.select_representatives(a, count, **options))
    for name, (selected, tau, used) in results.items():
        assert np.array_equal(selected, expected[0]), name
        assert (tau, used) == tuple(expected[1:]), name


@settings(max_examples=30, deadline=None)
@given(height=st.integers(1, 120), width=st.integers(1, 120), unknown=st.sampled_from([0.0, 0.01, 0.3]),
       scale=st.sampled_from([1.0, 1e-20, 1e19]), fraction=st.floats(0.001, 1.0),
       solver=st.sampled_from(["exact", "bisection", "fixed"]), data_seed=st.integers(0, 2**32 - 1))
def test_every_variant_gives_the_reference_gradient_and_tau(height, width, unknown, scale, fraction, solver, data_seed):
    rng = np.random.default_rng(data_seed)
    x = np.floor(rng.uniform(0, 1, (height, width)) * 9) / 9 * scale
    x[rng.uniform(size=x.shape) < unknown] = np.nan
    expected = gradient.gradient_magnitude(x)
    a = expected.ravel()
    count = max(1, int(fraction * np.count_nonzero(a)))
    try:
        expected_tau = kernel_tau.solve_tau(a, count, solver=solver)
    except ValueError:
        expected_tau = None  # a gradient no solver can weigh: the kernel refuses it too
    def gradient_and_tau():
        if expected_tau is None:
            with pytest.raises(ValueError):
                _native.solve_tau(a, count, solver=solver)
            return _native.gradient_magnitude(x), None
        return _native.gradient_magnitude(x), _native.solve_tau(a, count, solver=solver)

    for name, (magnitude, tau) in _under_each_set(gradient_and_tau).items():
        assert np.array_equal(magnitude, expected), name
        assert tau == expected_tau, name


@settings(max_examples=20, deadline=None)
@given(height=st.integers(1, 60), width=st.integers(1, 90), density=st.floats(0.01, 0.5),
       near_far=st.booleans(), blur=st.booleans(), extrapolate=st.booleans(), data_seed=st.integers(0, 2**32 - 1))
def test_every_variant_completes_depth_with_the_same_bits(height, width, density, near_far, blur, extrapolate,
                                                          data_seed):
    # The reconstructors' cores: the same code compiled for each set gives the same map (their
    # agreement with numpy is tests/test_completion_protocol.py's, test_biharmonic.py's, ...).
    rng = np.random.default_rng(data_seed)
    n = height * width
    indices = np.flatnonzero(rng.uniform(size=n) < density)
    if indices.size == 0:
        return
    values = 2.0 + 60.0 * rng.uniform(size=indices.size)
    size = (height, width)
    # A depth map with no-returns for the visibility step.
    depth = np.full(size, np.nan)
    depth.ravel()[indices] = values
    runs = {
        "morphological": lambda: _native.morphological_fill(indices, values, size, extrapolate=extrapolate,
                                                            blur=blur, near_far=near_far),
        "biharmonic": lambda: _native.biharmonic_fill(indices, values / 62.0, size),
        "harmonic": lambda: _native.harmonic_fill(indices, values / 62.0, size, max_iterations=20),
        "visibility": lambda: _native.hidden_returns(depth, reach=3, tolerance=0.1, tolerance_m=0.5),
    }
    for method, call in runs.items():
        results = _under_each_set(call)
        assert all(_same(results[name], results["baseline"]) for name in SETS), method


@settings(max_examples=15, deadline=None)
@given(height=st.integers(3, 30), width=st.integers(3, 30), variant=st.sampled_from(["L1", "L1-diag"]),
       ratio=st.floats(0.05, 0.6), data_seed=st.integers(0, 2**32 - 1))
def test_every_variant_iterates_l1_tv2_with_the_same_bits(height, width, variant, ratio, data_seed):
    from sparsescan.reconstruct.l1_tv2 import L1TV2Solver

    rng = np.random.default_rng(data_seed)
    count = max(1, int(ratio * height * width))
    indices = rng.choice(height * width, count, replace=False)
    values, start = rng.random(count), rng.random((height, width))

    def iterate():
        solver = L1TV2Solver((height, width), indices, values, variant=variant, initial=start, engine="native")
        records = tuple(tuple(sorted(solver.step().items())) for _ in range(5))
        return (solver.z.copy(), *(part.copy() for part in solver.dual), records)

    results = _under_each_set(iterate)
    assert all(_same(results[name], results["baseline"]) for name in SETS)


@pytest.mark.parametrize("tau", [None, 0.05])
def test_every_variant_streams_as_the_numpy_reference(tau):
    from sparsescan.sampling.kernel import streaming as kernel_streaming

    rng = np.random.default_rng(5)
    height, width = 90, 130
    rows, cols = grid_positions(height, 0.12), grid_positions(width, 0.12)
    x1 = _pilot(rng, rows, cols, levels=9, unknown=0.02)
    options = dict(count=x1.size // 4, neighbourhood="square", seed=11, tau=tau)
    expected = kernel_streaming.stream_refine(x1, rows, cols, height, width, engine="numpy", **options)

    def streamed():
        whole = _native.stream_refine(x1, rows, cols, height, width, **options)
        streamer = _native.Streamer(rows, cols, height, width, **options)
        by_row = np.concatenate([streamer.push_row(row) for row in x1] + [streamer.finish()])
        return whole, by_row

    for name, (whole, by_row) in _under_each_set(streamed).items():
        assert np.array_equal(whole[0], expected[0]) and np.array_equal(whole[1], expected[1]), name
        assert whole[2] == expected[2], name
        assert np.array_equal(by_row, expected[1]), name


def test_the_version_line_names_the_set_that_runs():
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "sparsescan", "--version"], capture_output=True, text=True, check=True)
    assert f"(native kernel, {SETS[0]} refinement)" in result.stdout
