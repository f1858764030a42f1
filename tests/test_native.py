"""The native kernel (sparsescan._native) against the numpy reference and the shared vectors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan import _native
from sparsescan.sampling import sample
from sparsescan.sampling.kernel import draw, gradient, pipeline
from sparsescan.sampling.kernel import tau as kernel_tau
from sparsescan.sampling.kernel import streaming as kernel_streaming
from sparsescan.sampling.kernel.bitmap import pack_bitmap
from sparsescan.sampling.kernel.grid import grid_positions
from sparsescan.scene import Scene

VECTORS = Path(__file__).resolve().parent / "vectors"


def real(hex_bits: str) -> float:
    return float(np.frombuffer(bytes.fromhex(hex_bits)[::-1], dtype="<f8")[0])


def packed(selected) -> str:
    return pack_bitmap(selected).hex()


def pilot_vectors():
    for path in sorted(VECTORS.glob("*.json")):
        content = json.loads(path.read_text())
        if content["kind"] == "pilot":
            yield path.stem, content


def _x1(content):
    rows, cols = np.array(content["rows"]), np.array(content["cols"])
    x1 = np.array([real(v) for v in content["x1"]]).reshape(rows.size, cols.size)
    return x1, rows, cols


def test_vectors_are_up_to_date_with_the_numpy_reference():
    result = subprocess.run([sys.executable, str(VECTORS / "generate.py"), "--check"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("name,content", list(pilot_vectors()), ids=lambda v: v if isinstance(v, str) else "")
def test_both_engines_reproduce_the_refinement_vectors(name, content):
    x1, rows, cols = _x1(content)
    height, width = content["height"], content["width"]
    ratio = real(content["ratio"])
    assert np.array_equal(_native.grid_positions(height, ratio), rows)
    assert np.array_equal(_native.grid_positions(width, ratio), cols)
    expected_gradient = np.array([real(v) for v in content["gradient"]]).reshape(x1.shape)
    assert np.array_equal(_native.gradient_magnitude(x1), expected_gradient)
    assert np.array_equal(gradient.gradient_magnitude(x1), expected_gradient)
    for case in content["refine"]:
        options = dict(count=case["count"], neighbourhood=case["shape"], draw=case["draw"], seed=case["seed"],
                       solver=case["solver"], iterations=case["iterations"])
        selected, s2, tau, used = _native.refine_knn(x1, rows, cols, height, width, **options)
        assert packed(selected) == case["selected"], case
        assert s2.dtype == np.int64 and s2.tolist() == case["s2"], case
        assert np.float64(tau).tobytes() == np.float64(real(case["tau"])).tobytes(), case
        assert used == case["iterations_used"], case
        numpy_options = dict(options)
        sel_ref, s2_ref, tau_ref, used_ref = pipeline.refine_knn(x1, rows, cols, height, width, **numpy_options)
        assert np.array_equal(sel_ref, selected) and np.array_equal(s2_ref, s2)
        assert (tau_ref, used_ref) == (tau, used)


@pytest.mark.parametrize("name,content", list(pilot_vectors()), ids=lambda v: v if isinstance(v, str) else "")
def test_both_engines_reproduce_the_streaming_vectors(name, content):
    x1, rows, cols = _x1(content)
    for case in content["stream"]:
        tau = None if case["tau_given"] is None else real(case["tau_given"])
        for engine in ("native", "numpy"):
            selected, s2, tau_end = kernel_streaming.stream_refine(
                x1, rows, cols, content["height"], content["width"], count=case["count"], neighbourhood=case["shape"],
                seed=case["seed"], tau=tau, engine=engine)
            assert packed(selected) == case["selected"], (engine, case)
            assert list(s2) == case["s2"], (engine, case)
            assert tau_end == real(case["tau_end"]), (engine, case)


def test_oracle_and_splitmix_vectors():
    oracle = json.loads((VECTORS / "oracle_disc.json").read_text())
    depth = np.array([real(v) for v in oracle["depth"]]).reshape(oracle["height"], oracle["width"])
    a = _native.gradient_magnitude(depth).ravel()
    assert np.array_equal(a, gradient.gradient_magnitude(depth).ravel())
    for case in oracle["oracle"]:
        selected, tau, used = _native.select_representatives(
            a, case["count"], draw=case["draw"], seed=case["seed"], solver=case["solver"], iterations=case["iterations"])
        assert packed(selected) == case["selected"] and tau == real(case["tau"]) and used == case["iterations_used"]
        numpy = pipeline.oracle_select(depth, case["count"], draw=case["draw"], seed=case["seed"],
                                       solver=case["solver"], iterations=case["iterations"])
        assert packed(numpy[0]) == case["selected"] and numpy[1:] == (tau, used)
    streams = json.loads((VECTORS / "splitmix64.json").read_text())["streams"]
    for stream in streams:
        expected = [real(u) for u in stream["uniforms"]]
        assert _native.splitmix64_uniform(int(stream["seed"]), 16).tolist() == expected
        assert draw.splitmix64_uniform(int(stream["seed"]), 16).tolist() == expected


@settings(max_examples=25, deadline=None)
@given(height=st.integers(8, 70), width=st.integers(8, 70), ratio=st.floats(0.05, 0.45),
       levels=st.integers(1, 12), fraction=st.floats(0.0, 1.0), seed=st.integers(0, 2**64 - 1),
       shape=st.sampled_from(["square", "diamond", "8nn"]), draw=st.sampled_from(["random", "deterministic"]),
       solver=st.sampled_from(["exact", "bisection"]), data_seed=st.integers(0, 2**32 - 1))
def test_same_seed_gives_bit_identical_patterns_in_both_engines(height, width, ratio, levels, fraction, seed,
                                                                 shape, draw, solver, data_seed):
    rows, cols = grid_positions(height, ratio), grid_positions(width, ratio)
    if rows.size < 2 or cols.size < 2:
        return
    rng = np.random.default_rng(data_seed)
    # Few levels: flat patches and ties, the cases where rounding or tie order would show.
    x1 = np.floor(rng.uniform(0, 1, (rows.size, cols.size)) * levels) / levels
    x1[rng.uniform(size=x1.shape) < 0.05] = np.nan
    count = int(fraction * x1.size)
    options = dict(count=count, draw=draw, seed=seed, solver=solver, iterations=64)
    native = _native.refine_knn(x1, rows, cols, height, width, neighbourhood=shape, **options)
    numpy = pipeline.refine_knn(x1, rows, cols, height, width, neighbourhood=shape, **options)
    assert np.array_equal(native[0], numpy[0])
    assert np.array_equal(native[1], numpy[1])
    assert native[2:] == numpy[2:]


@settings(max_examples=40, deadline=None)
@given(height=st.integers(1, 40), width=st.integers(1, 40),
       share=st.sampled_from([0.0, 0.005, 0.02, 0.1, 0.4, 1.0]), scale=st.sampled_from([1.0, 1e-20, 1e19]),
       data_seed=st.integers(0, 2**32 - 1))
def test_the_kernel_s_gradient_is_the_reference_s_bit_for_bit(height, width, share, scale, data_seed):
    # Few unknowns take the kernel's plain rows with repairs, many its general form; tiny and
    # huge scales put squared sums at binary32's subnormals and beyond its range (+inf).
    rng = np.random.default_rng(data_seed)
    x = np.floor(rng.uniform(0, 1, (height, width)) * 9) / 9 * scale
    x[rng.uniform(size=x.shape) < share] = np.nan
    expected = gradient.gradient_magnitude(x)
    assert np.array_equal(_native.gradient_magnitude(x), expected)


@settings(max_examples=40, deadline=None)
@given(size=st.integers(450, 6000), spread=st.floats(0.0, 12.0), flat=st.floats(0.0, 0.6),
       levels=st.sampled_from([0, 3, 40]), fraction=st.floats(0.001, 0.9), data_seed=st.integers(0, 2**32 - 1))
def test_the_kernel_s_exact_tau_selection_equals_the_reference_s_sort(size, spread, flat, levels, fraction,
                                                                         data_seed):
    # Large enough for the kernel's bracketed selection (not its fallback sort); decades of
    # spread, flat shares and few distinct values (ties across the bracket's ends).
    rng = np.random.default_rng(data_seed)
    a = 10.0 ** (-spread * rng.uniform(size=size))
    if levels:
        a = np.ceil(a * levels) / levels
    a[rng.uniform(size=size) < flat] = 0.0
    count = max(1, int(fraction * np.count_nonzero(a)))
    try:
        reference = kernel_tau.solve_tau(a, count, solver="exact")
    except ValueError as error:
        with pytest.raises(ValueError, match="no root"):
            _native.solve_tau(a, count, solver="exact")
        assert "2^-63" in str(error)
        return
    assert _native.solve_tau(a, count, solver="exact") == reference


def _scene() -> Scene:
    yy, xx = np.mgrid[0:90, 0:120]
    depth = np.where((yy - 45) ** 2 + (xx - 60) ** 2 < 25 ** 2, 0.8, 0.2 + 0.002 * xx)
    return Scene(depth=depth, valid=np.ones(depth.shape, dtype=bool))


@pytest.mark.parametrize("k,shape", [(4, "square"), (4, "diamond"), (8, "8nn")])
def test_sampler_engines_agree_through_sample(k, shape):
    acquisitions = [sample(_scene(), "knn", ratio=0.2, k=k, neighbourhood=shape, rng=17, engine=engine)
                    for engine in ("native", "numpy")]
    native, numpy = acquisitions
    assert native.info["engine"] == "native" and numpy.info["engine"] == "numpy"
    assert np.array_equal(native.indices, numpy.indices)
    assert np.array_equal(native.pattern_code, numpy.pattern_code)
    assert native.info["tau"] == numpy.info["tau"]


@pytest.mark.parametrize("draw", ["random", "deterministic"])
def test_oracle_engines_agree(draw):
    acquisitions = [sample(_scene(), "oracle", ratio=0.1, draw=draw, rng=4, engine=engine)
                    for engine in ("native", "numpy")]
    assert np.array_equal(acquisitions[0].indices, acquisitions[1].indices)
    assert acquisitions[0].info["tau"] == acquisitions[1].info["tau"]


def test_streaming_with_the_two_pass_tau_gives_the_two_pass_pattern():
    two_pass = sample(_scene(), "knn", ratio=0.2, rng=3, engine="native")
    streamed = sample(_scene(), "knn-streaming", ratio=0.2, rng=3, tau=two_pass.info["tau"])
    assert np.array_equal(np.sort(two_pass.indices), np.sort(streamed.indices))
    assert np.array_equal(two_pass.pattern_code, streamed.pattern_code)
    # The refinement is measured row by row, interleaved with the pilot rows.
    names = [s.name for s in streamed.stages]
    assert names[0] == names[1] == "pilot" and "refinement" in names[2:-1]


def test_running_tau_streaming_spends_at_most_the_budget():
    acquisition = sample(_scene(), "knn-streaming", ratio=0.2, rng=5)
    target = acquisition.info["representatives_target"]
    assert 0 < acquisition.info["representatives_selected"] <= 1.2 * target
    assert np.unique(acquisition.indices).size == acquisition.indices.size
    assert acquisition.info["tau_end"] > 0


# --- bad input: a clear error naming the parameter, never a crash ---------------------------

X1 = np.linspace(0, 1, 64).reshape(8, 8)
ROWS = grid_positions(25, 0.1)
COLS = grid_positions(25, 0.1)


def _refine(**overrides):
    args = dict(x1=X1, rows=ROWS, cols=COLS, height=25, width=25)
    options = dict(count=16, neighbourhood="square", draw="random", seed=1, solver="exact", iterations=64)
    for key, value in overrides.items():
        (args if key in args else options)[key] = value
    return _native.refine_knn(args["x1"], args["rows"], args["cols"], args["height"], args["width"], **options)


@pytest.mark.parametrize("overrides,match", [
    (dict(count=65), "count"),
    (dict(count=-1), "count"),
    (dict(neighbourhood="hexagon"), "neighbourhood"),
    (dict(draw="lottery"), "draw"),
    (dict(solver="newton"), "solver"),
    (dict(iterations=0), "iterations"),
    (dict(seed=-1), "seed"),
    (dict(seed=2**64), "seed"),
    (dict(seed=True), "seed"),
    (dict(x1=X1[:7]), "x1"),
    (dict(x1=np.zeros((8, 8, 1))), "x1"),
    (dict(rows=ROWS[::-1]), "increasing"),
    (dict(rows=np.array([1, 4, 7, 11, 14, 17, 20, 30])), "inside"),
    (dict(rows=np.array([-1, 4, 7, 11, 14, 17, 20, 23])), "rows"),
    (dict(height=0), "size"),
    (dict(x1=np.where(X1 > 0.5, np.inf, X1)), "pilot"),
])
def test_refine_knn_refuses_bad_input(overrides, match):
    with pytest.raises((ValueError, TypeError), match=match):
        _refine(**overrides)


@pytest.mark.parametrize("ratio", [0.0, 1.0, -0.2, 1.5, float("nan"), float("inf")])
def test_ratio_outside_the_open_interval_raises(ratio):
    with pytest.raises(ValueError, match="ratio"):
        _native.grid_positions(25, ratio)


def test_other_entry_points_refuse_bad_input():
    with pytest.raises(ValueError, match="gradient"):
        _native.solve_tau(np.array([0.1, np.nan]), 1)
    with pytest.raises(ValueError, match="gradient"):
        _native.select_representatives(np.array([0.1, -1.0]), 1)
    with pytest.raises(ValueError, match="empty"):
        _native.solve_tau(np.array([]), 0)
    with pytest.raises(ValueError, match="2-D"):
        _native.gradient_magnitude(np.zeros(5))
    with pytest.raises(ValueError, match="selected"):
        _native.expand_representatives(np.zeros((3, 3), dtype=bool), ROWS, COLS, "square", (25, 25))
    with pytest.raises(ValueError, match="neighbourhood"):
        _native.expand_representatives(np.zeros((8, 8), dtype=bool), ROWS, COLS, "circle", (25, 25))
    with pytest.raises(ValueError, match="tau"):
        _native.stream_refine(X1, ROWS, COLS, 25, 25, count=4, tau=-1.0)
    with pytest.raises(ValueError, match="n must be"):
        _native.splitmix64_uniform(0, -3)
    with pytest.raises(TypeError):
        _native.refine_knn(X1, ROWS, COLS, 25, 25, count=1.5)


def test_fixed_solver_is_offered_natively_and_meets_the_budget():
    a = _native.gradient_magnitude(np.random.default_rng(0).uniform(size=(60, 60))).ravel()
    tau, used = _native.solve_tau(a, 900, solver="fixed")
    assert 1 <= used <= 64
    assert abs(np.minimum(tau * a, 1.0).sum() - 900) < 1.0
    exact, _ = _native.solve_tau(a, 900, solver="exact")
    assert abs(tau - exact) / exact < 1e-3


@pytest.mark.parametrize("solver", ["exact", "bisection", "fixed"])
def test_subnormal_gradients_match_the_reference_and_do_not_crash(solver):
    # Found by fuzzing: 1 / min(a > 0) overflows to +inf on a subnormal gradient, so the
    # bisection's tau is +inf without the degenerate case; 0 * inf = NaN selects nothing.
    a = np.array([5e-324, 0.5, 0.0, 0.25, 1e-310, 0.0, 0.7])
    for count in (1, 3, 5):
        native = _native.select_representatives(a, count, draw="random", seed=3, solver=solver)
        with np.errstate(invalid="ignore"):
            numpy = draw.select_representatives(a, count, draw="random", seed=3, solver=solver)
        assert np.array_equal(native[0], numpy[0]) and native[1:] == numpy[1:]


@pytest.mark.parametrize("engine", ["native", "numpy"])
def test_streaming_refuses_pilot_values_whose_gradient_overflows(engine):
    # Found by fuzzing: finite but huge pilot values give an infinite gradient, which made the
    # running tau NaN; both engines now refuse it, as the two-pass sampler does.
    x1 = X1.copy()
    x1[3, 3], x1[3, 5] = 1e308, -1e308
    with pytest.raises(ValueError, match="gradient"):
        kernel_streaming.stream_refine(x1, ROWS, COLS, 25, 25, count=4, engine=engine)


def test_any_memory_layout_or_dtype_gives_the_reference_pattern():
    rows, cols = grid_positions(60, 0.1), grid_positions(80, 0.1)
    x1 = np.random.default_rng(0).uniform(size=(rows.size, cols.size))
    expected = pipeline.refine_knn(x1, rows, cols, 60, 80, count=50, neighbourhood="square", seed=3)
    for variant in (np.asfortranarray(x1), x1.tolist(), np.repeat(x1, 2, axis=1)[:, ::2]):
        selected, s2, _, _ = _native.refine_knn(variant, list(rows), cols.astype(np.int32), 60, 80,
                                                count=50, neighbourhood="square", seed=3)
        assert np.array_equal(selected, expected[0]) and np.array_equal(s2, expected[1])
    assert np.array_equal(_native.gradient_magnitude(np.asfortranarray(x1)), gradient.gradient_magnitude(x1))
    # The binding copies a strided view row by row: a crop, a column step, reversed rows and columns.
    wide = np.random.default_rng(1).uniform(size=(12, 40))
    for view in (wide[2:10, 5:33], wide[:, ::3], wide[::-1, ::-2], np.asfortranarray(wide)[1:, :-1]):
        assert not view.flags.c_contiguous
        assert np.array_equal(_native.gradient_magnitude(view), gradient.gradient_magnitude(np.ascontiguousarray(view)))


def _pilot_sensor(depth, ratio, reserve):
    """A sensor over ``depth`` that has measured the pilot grid at ``ratio`` (reserving
    ``reserve`` samples first, or none), with that grid."""
    from sparsescan.sensor import SimulatedLidar

    lidar = SimulatedLidar(Scene(depth=depth, valid=np.ones(depth.shape, dtype=bool)))
    rows, cols = grid_positions(depth.shape[0], ratio), grid_positions(depth.shape[1], ratio)
    if reserve:
        lidar.reserve(reserve)
    pilot = (rows[:, None] * depth.shape[1] + cols[None, :]).ravel()
    x1 = lidar.measure(pilot, stage="pilot").reshape(rows.size, cols.size)
    return lidar, x1, rows, cols


@settings(max_examples=25, deadline=None)
@given(height=st.integers(8, 50), width=st.integers(8, 50), ratio=st.floats(0.05, 0.3), fraction=st.floats(0.0, 1.0),
       reserve=st.booleans(), shape=st.sampled_from(["square", "diamond", "8nn"]), seed=st.integers(0, 2**64 - 1),
       data_seed=st.integers(0, 2**32 - 1))
def test_refinement_measured_by_the_kernel_records_what_refine_and_measure_do(height, width, ratio, fraction, reserve,
                                                                             shape, seed, data_seed):
    depth = np.floor(np.random.default_rng(data_seed).uniform(0, 1, (height, width)) * 7) / 7
    first, x1, rows, cols = _pilot_sensor(depth, ratio, 0)
    if rows.size < 2 or cols.size < 2:
        return
    options = dict(count=int(fraction * x1.size), neighbourhood=shape, seed=seed)
    selected, s2, tau, used = _native.refine_knn(x1, rows, cols, height, width, **options)
    first.measure(s2, stage="refinement")
    # Without a reservation the record has no room for S2: the sensor grows it and asks again.
    second, x1, _, _ = _pilot_sensor(depth, ratio, (x1.size + s2.size) if reserve else 0)
    def kernel(*sensor):
        chosen, n, *solved = _native.refine_knn(x1, rows, cols, height, width, into=sensor, **options)
        return n, (chosen, *solved)

    values, result = second.measure_computed(kernel, stage="refinement")
    assert np.array_equal(result[0], selected) and result[1:] == (tau, used)
    assert np.array_equal(second.measured_indices, first.measured_indices)
    assert np.array_equal(second.measured_values, first.measured_values)
    assert np.array_equal(values, depth.ravel()[s2]) and not values.flags.writeable
    assert [(s.name, s.indices.tolist()) for s in second.stages] == [(s.name, s.indices.tolist()) for s in first.stages]
    assert np.array_equal(second.measured_mask, first.measured_mask)


def test_a_refinement_the_sensor_refuses_is_measured_by_nothing():
    depth = np.linspace(0, 1, 40 * 50).reshape(40, 50)
    lidar, x1, rows, cols = _pilot_sensor(depth, 0.1, 0)
    selected, s2, _, _ = _native.refine_knn(x1, rows, cols, 40, 50, count=20, seed=3)
    lidar.measure(s2[5:6], stage="earlier")
    before = (lidar.measured_indices.copy(), lidar.measured_mask.copy(), len(lidar.stages))
    def kernel(*sensor):
        chosen, n, *solved = _native.refine_knn(x1, rows, cols, 40, 50, count=20, seed=3, into=sensor)
        assert n == -s2.size - 1 and np.array_equal(chosen, selected)
        return n, solved

    assert lidar.measure_computed(kernel, stage="refinement") is None
    assert np.array_equal(lidar.measured_indices, before[0]) and np.array_equal(lidar.measured_mask, before[1])
    assert len(lidar.stages) == before[2]
    with pytest.raises(ValueError, match="already measured"):
        lidar.measure(s2, stage="refinement")
