"""Gradient-based sampling [12]: tau solvers (eq. 7-8, Appendix B), probabilities, PRNG, draws."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from sparsescan.sampling.kernel.draw import select_representatives, splitmix64_uniform
from sparsescan.sampling.kernel.gradient import gradient_magnitude
from sparsescan.sampling.kernel.tau import probabilities, solve_tau

# Gradients of depth in [0, 1] are 0 or well above the subnormal range (docs/kernel.md §4).
gradients = arrays(np.float64, st.integers(2, 300),
                   elements=st.one_of(st.just(0.0), st.floats(1e-9, 10)))


def expected_count(a, count, tau):
    return probabilities(a, count, tau).sum()


@settings(max_examples=200)
@given(a=gradients, fraction=st.floats(0.0, 1.0))
def test_exact_tau_is_the_root_of_g(a, fraction):
    count = int(fraction * a.size)
    tau, iterations = solve_tau(a, count, solver="exact")
    assert iterations == 0
    assert expected_count(a, count, tau) == pytest.approx(count, abs=1e-6 * max(count, 1))
    p = probabilities(a, count, tau)
    assert np.all((p >= 0) & (p <= 1))


@settings(max_examples=100)
@given(a=gradients, fraction=st.floats(0.01, 0.99))
def test_bisection_reaches_half_a_sample_within_64_iterations(a, fraction):
    count = int(fraction * a.size)
    tau, iterations = solve_tau(a, count, solver="bisection", iterations=64)
    if math.isinf(tau) or count == 0:
        return
    assert 1 <= iterations <= 64
    assert abs(expected_count(a, count, tau) - count) <= 0.5 + 1e-9 or iterations == 64


def test_bisection_agrees_with_exact_on_a_real_gradient():
    rng = np.random.default_rng(5)
    image = np.cumsum(rng.standard_normal((80, 90)), axis=1) / 30
    a = gradient_magnitude(image).ravel()
    count = 900
    exact, _ = solve_tau(a, count, solver="exact")
    approx, used = solve_tau(a, count, solver="bisection", iterations=200)
    assert used < 64  # the paper: "less than 32 for all locations" on its images
    assert abs(expected_count(a, count, approx) - count) <= 0.5
    assert approx == pytest.approx(exact, rel=1e-3)


def test_flat_image_still_gives_the_budget():
    a = np.zeros(1000)
    tau, _ = solve_tau(a, 100)
    p = probabilities(a, 100, tau)
    assert p.sum() == pytest.approx(100)
    chosen, _, _ = select_representatives(a, 100, draw="deterministic")
    assert chosen.sum() == 100


def test_few_edges_saturate_and_the_rest_is_spread_evenly():
    a = np.zeros(100)
    a[:5] = 1.0
    p = probabilities(a, 25, solve_tau(a, 25)[0])
    assert np.all(p[:5] == 1.0) and np.allclose(p[5:], 20 / 95)


def test_splitmix64_reference_values():
    # SplitMix64 seeded with 0: the first outputs are 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4.
    u = splitmix64_uniform(0, 2)
    assert u[0] == (0xE220A8397B1DCDAF >> 11) * 2.0**-53
    assert u[1] == (0x6E789E6AA1B965F4 >> 11) * 2.0**-53


@given(seed=st.integers(0, 2**64 - 1), n=st.integers(0, 50))
def test_uniforms_are_in_unit_interval_and_reproducible(seed, n):
    u = splitmix64_uniform(seed, n)
    assert u.shape == (n,) and np.all((u >= 0) & (u < 1))
    assert np.array_equal(u, splitmix64_uniform(seed, n))


def test_random_draw_count_concentrates_on_the_budget():
    rng = np.random.default_rng(1)
    a = np.abs(rng.standard_normal(20_000))
    counts = [select_representatives(a, 2000, seed=s)[0].sum() for s in range(20)]
    assert abs(np.mean(counts) - 2000) < 3 * math.sqrt(2000 / 20) + 5


def test_deterministic_draw_takes_the_largest_gradients_ties_by_index():
    a = np.array([0.0, 3.0, 1.0, 3.0, 2.0])
    chosen, _, _ = select_representatives(a, 3, draw="deterministic")
    assert chosen.tolist() == [False, True, False, True, True]


def test_gradient_matches_numpy_gradient_and_handles_nan_and_thin_images():
    rng = np.random.default_rng(0)
    x = rng.random((6, 7))
    gy, gx = np.gradient(x)
    # docs/kernel.md §2 v1.2: the square root in binary32, of the binary64 sum rounded to it.
    single = np.sqrt((gx * gx + gy * gy).astype(np.float32)).astype(np.float64)
    assert np.array_equal(gradient_magnitude(x), single)
    assert np.allclose(single, np.sqrt(gx * gx + gy * gy), rtol=2**-23, atol=0)
    x[2, 3] = np.nan
    assert np.all(np.isfinite(gradient_magnitude(x)))
    assert gradient_magnitude(np.ones((1, 5))).shape == (1, 5)


@pytest.mark.parametrize("a, count, message", [
    (np.array([1.0, -1.0]), 1, "non-negative"),
    (np.array([1.0, np.nan]), 1, "finite"),
    (np.array([]), 0, "empty"),
    (np.array([1.0, 2.0]), 3, "count"),
    (np.array([1.0, 2.0]), -1, "count"),
])
def test_bad_gradient_input(a, count, message):
    with pytest.raises(ValueError, match=message):
        solve_tau(a, count)


def test_unknown_solver_and_draw_are_refused():
    with pytest.raises(ValueError, match="solver"):
        solve_tau(np.ones(4), 2, solver="newton")
    with pytest.raises(ValueError, match="draw"):
        select_representatives(np.ones(4), 2, draw="greedy")


# --- the rest of the kernel mirror: fixed point, bitmap, pipeline, engine, layout -------------

def test_fixed_point_tau_meets_the_budget_and_agrees_with_exact():
    from sparsescan.sampling.kernel.tau import GRADIENT_SCALE, probabilities_fixed, solve_tau_fixed

    rng = np.random.default_rng(2)
    a = gradient_magnitude(np.cumsum(rng.standard_normal((60, 70)), axis=1) / 30).ravel()
    tau, used, multiplier = solve_tau_fixed(a, 700)
    assert 1 <= used <= 64 and tau == multiplier / GRADIENT_SCALE
    # Q32 probabilities sum to the budget within half a sample (the stopping rule) or one step.
    expected = probabilities_fixed(a, 700, tau, multiplier).sum(dtype=np.uint64) / 2**32
    assert abs(expected - 700) <= 1.0
    assert tau == pytest.approx(solve_tau(a, 700, solver="exact")[0], rel=1e-3)
    assert solve_tau(a, 700, solver="fixed") == (tau, used)


def test_fixed_point_draw_is_the_top_32_bits_against_q32_probabilities():
    from sparsescan.sampling.kernel.draw import splitmix64_raw
    from sparsescan.sampling.kernel.tau import probabilities_fixed, solve_tau_fixed

    a = np.abs(np.random.default_rng(4).standard_normal(5000))
    selected, tau, used = select_representatives(a, 500, seed=9, solver="fixed")
    _, _, multiplier = solve_tau_fixed(a, 500)
    expected = (splitmix64_raw(9, a.size) >> np.uint64(32)) < probabilities_fixed(a, 500, tau, multiplier)
    assert np.array_equal(selected, expected) and abs(int(selected.sum()) - 500) < 5 * math.sqrt(500)


@given(bits=st.lists(st.booleans(), max_size=70))
def test_bitmap_round_trip_in_the_kernels_bit_order(bits):
    from sparsescan.sampling.kernel.bitmap import bitmap_bytes, pack_bitmap, unpack_bitmap

    data = pack_bitmap(np.array(bits, dtype=bool))
    assert len(data) == bitmap_bytes(len(bits))
    assert unpack_bitmap(data, len(bits)).tolist() == bits
    for j, bit in enumerate(bits):  # bit j is bit j % 8, least significant first, of byte j // 8
        assert bool(data[j // 8] >> (j % 8) & 1) == bit


def test_unpacking_a_short_bitmap_is_refused():
    from sparsescan.sampling.kernel.bitmap import unpack_bitmap

    with pytest.raises(ValueError, match="needs 2 bytes"):
        unpack_bitmap(b"\x01", 9)


def test_oracle_select_is_the_selection_on_the_truths_gradient():
    from sparsescan.sampling.kernel.pipeline import oracle_select

    depth = np.random.default_rng(6).uniform(size=(30, 40))
    depth[3, 4] = np.nan
    selected, tau, used = oracle_select(depth, 120, seed=5, solver="bisection")
    assert np.array_equal(selected, select_representatives(gradient_magnitude(depth).ravel(), 120, seed=5,
                                                           solver="bisection")[0])
    assert used >= 1 and tau > 0


def test_refine_knn_takes_the_old_shape_keyword_with_a_warning():
    from sparsescan.sampling.kernel.grid import grid_positions
    from sparsescan.sampling.kernel.pipeline import refine_knn

    rows, cols = grid_positions(30, 0.1), grid_positions(40, 0.1)
    x1 = np.random.default_rng(1).uniform(size=(rows.size, cols.size))
    new = refine_knn(x1, rows, cols, 30, 40, count=5, neighbourhood="diamond", seed=2)
    with pytest.warns(DeprecationWarning, match="neighbourhood="):
        old = refine_knn(x1, rows, cols, 30, 40, count=5, shape="diamond", seed=2)
    assert np.array_equal(new[1], old[1])
    with pytest.raises(ValueError, match="disagree"), pytest.warns(DeprecationWarning):
        refine_knn(x1, rows, cols, 30, 40, count=5, neighbourhood="square", shape="diamond")
    with pytest.raises(ValueError, match="neighbourhood must be one of"):
        refine_knn(x1, rows, cols, 30, 40, count=5, neighbourhood="hexagon")


def test_engine_choice():
    from sparsescan.engine import native_available, resolve_engine

    assert resolve_engine(None) == ("native" if native_available() else "numpy")
    assert resolve_engine("numpy") == "numpy"
    with pytest.raises(ValueError, match="engine"):
        resolve_engine("gpu")


def _imports(path):
    import ast

    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield "." * node.level + (node.module or "")
        elif isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)


def test_the_kernel_mirror_and_the_sensor_import_only_downward():
    from pathlib import Path

    import sparsescan

    root = Path(sparsescan.__file__).parent
    kernel = root / "sampling" / "kernel"
    # The table of kernel/__init__.py: a module imports only those above it in the kernel's order.
    order = ["grid", "gradient", "tau", "draw", "expand", "bitmap", "pipeline", "streaming"]
    assert sorted(p.stem for p in kernel.glob("*.py") if p.stem != "__init__") == sorted(order)
    for position, name in enumerate(order):
        for module in _imports(kernel / f"{name}.py"):
            if module.startswith("..."):
                # The ground floor: checks, the deprecation table, the engine (which holds _native).
                assert module in ("..._validate", "...deprecation", "...engine"), (name, module)
            elif module.startswith(".."):
                raise AssertionError((name, module))  # nothing of sampling/ above the kernel
            elif module.startswith("."):
                assert order.index(module[1:]) < position, (name, module)
            else:
                assert module in ("__future__", "functools", "math", "numpy", "warnings"), (name, module)
    assert all(not m.startswith(".") or m in ("._validate", ".") for m in _imports(root / "engine.py"))
    sensor = set(_imports(root / "sensor.py"))
    # .engine holds the compiled kernel, on the ground floor (it imports nothing above it).
    assert not any("sampling" in m for m in sensor) and sensor <= {"__future__", "threading", "time", "dataclasses", "collections.abc",
                                                                    "numpy", "._validate", ".scene", ".engine"}
