"""Second-order operators of [24] and the L1-TV2 solver, checked against an exact LP optimum."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from sparsescan.acquisition import Acquisition
from sparsescan.operators.base import dot_test, operator_norm
from sparsescan.operators.second_order import (
    TV2, HorizontalSecondDifference, MixedSecondDifference, VerticalSecondDifference,
    centred_difference_matrix, second_difference_matrix)
from sparsescan.reconstruct import reconstruct
from sparsescan.reconstruct.l1_tv2 import TV2_NORM_SQUARED, l1_tv2, tv2_objective

SHAPES = [(3, 3), (5, 8), (11, 7)]


# -- operators ------------------------------------------------------------------------------------
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("make", [VerticalSecondDifference, HorizontalSecondDifference, MixedSecondDifference,
                                  lambda s: TV2(s, variant="L1"), lambda s: TV2(s, variant="L1-diag")])
def test_dot_test(shape, make):
    assert dot_test(make(shape), trials=4, rtol=1e-12) < 1e-12


def test_stencils_by_hand():
    z = np.zeros((5, 6))
    z[2, 3] = 1.0
    v = VerticalSecondDifference(z.shape).forward(z)
    np.testing.assert_array_equal(v[:, 3], [1.0, -2.0, 1.0])
    assert np.count_nonzero(v) == 3
    h = HorizontalSecondDifference(z.shape).forward(z)
    np.testing.assert_array_equal(h[2], [0.0, 1.0, -2.0, 1.0])
    # Mixed term on the bilinear surface r * c: its cross derivative is 1, the stencil spans 2 x 2.
    rows, cols = np.indices((5, 6))
    m = MixedSecondDifference(z.shape).forward((rows * cols).astype(float))
    np.testing.assert_allclose(m, -0.5 * 4.0)


def test_planes_and_bilinear_surfaces_are_the_null_space():
    rows, cols = np.indices((9, 10)).astype(float)
    plane = 0.3 + 0.02 * rows - 0.01 * cols
    bilinear = rows * cols
    assert np.abs(TV2(plane.shape, variant="L1-diag").forward(plane)).max() < 1e-12
    # Without the diagonal term, r*c costs nothing; with it, it does: the point of "L1-diag".
    assert np.abs(TV2(bilinear.shape, variant="L1").forward(bilinear)).max() < 1e-12
    assert np.abs(TV2(bilinear.shape, variant="L1-diag").forward(bilinear)).max() > 1.0


@pytest.mark.parametrize("variant", ["L1", "L1-diag"])
def test_sparse_matrix_matches_operator(variant):
    op = TV2((6, 9), variant=variant)
    z = np.random.default_rng(0).standard_normal((6, 9))
    np.testing.assert_allclose(op.as_sparse() @ z.ravel(), op.forward(z), atol=1e-13)
    np.testing.assert_allclose(op.split(op.forward(z))[0], VerticalSecondDifference((6, 9)).forward(z))


def test_norm_bound_used_by_the_solver_holds():
    for variant in ("L1", "L1-diag"):
        norm = operator_norm(TV2((16, 16), variant=variant), iterations=2000, tol=1e-12)
        assert norm**2 <= TV2_NORM_SQUARED
        assert norm**2 > 0.8 * TV2_NORM_SQUARED  # the bound is not loose


def test_operator_rejects_bad_shapes():
    with pytest.raises(ValueError, match="shape\\[0\\]"):
        TV2((2, 5))
    with pytest.raises(ValueError, match="variant"):
        TV2((5, 5), variant="L2")
    with pytest.raises(ValueError, match="expects input of shape"):
        TV2((5, 5)).forward(np.zeros((5, 6)))
    assert second_difference_matrix(4).shape == (2, 4)
    assert centred_difference_matrix(4).shape == (2, 4)


# -- solver -----------------------------------------------------------------------------------------
def piecewise_planar(shape, seed=0):
    rows, cols = np.indices(shape).astype(float)
    gen = np.random.default_rng(seed)
    depth = 0.4 + 0.02 * rows + 0.01 * cols
    depth = np.where(cols > 0.6 * rows + 3, 0.7 - 0.015 * cols + 0.005 * rows, depth)
    return np.clip(depth + 0.002 * gen.standard_normal(shape), 0, 1)


def make_acquisition(truth, ratio=0.3, seed=1, nan_fraction=0.0):
    gen = np.random.default_rng(seed)
    indices = gen.choice(truth.size, int(ratio * truth.size), replace=False)
    values = truth.ravel()[indices].copy()
    values[gen.random(indices.size) < nan_fraction] = np.nan
    return Acquisition(shape=truth.shape, indices=indices, values=values, stages=(), sampler="test",
                       ratio_target=ratio)


def exact_l1_tv2(acq, variant, epsilon):
    """The LP optimum: min 1^T t  s.t. -t <= K z <= t, |z_S - y| <= epsilon (HiGHS)."""
    n = acq.size
    K = TV2(acq.shape, variant=variant).as_sparse()
    m = K.shape[0]
    eye = sp.identity(m, format="csr")
    A = sp.vstack([sp.hstack([K, -eye]), sp.hstack([-K, -eye])], format="csr")
    cost = np.concatenate([np.zeros(n), np.ones(m)])
    bounds = [(None, None)] * n + [(0, None)] * m
    for i, y in zip(acq.indices, acq.values):
        if np.isfinite(y):
            bounds[i] = (y - epsilon, y + epsilon)
    res = linprog(cost, A_ub=A, b_ub=np.zeros(2 * m), bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return res.fun, res.x[:n].reshape(acq.shape)


@pytest.mark.parametrize("variant", ["L1", "L1-diag"])
@pytest.mark.parametrize("epsilon", [0.0, 0.01])
def test_reaches_the_exact_optimum(variant, epsilon):
    truth = piecewise_planar((12, 12))
    acq = make_acquisition(truth, ratio=0.3, nan_fraction=0.1)
    optimum, _ = exact_l1_tv2(acq, variant, epsilon)
    z, info = l1_tv2(acq, variant=variant, epsilon=epsilon, tol=1e-9, max_iterations=30000)
    assert info.objective == pytest.approx(tv2_objective(z, variant=variant), rel=1e-12)
    assert info.objective >= optimum - 1e-9
    assert info.objective == pytest.approx(optimum, rel=2e-4)
    assert info.options["initial_objective"] > info.objective


def test_objective_decreases_from_the_warm_start():
    truth = piecewise_planar((30, 40), seed=2)
    acq = make_acquisition(truth, ratio=0.15, seed=3)
    _, info = l1_tv2(acq, tol=1e-12, max_iterations=400)
    objectives = np.array([record["objective"] for record in info.history])
    assert info.iterations == 400 and not info.converged
    # PDHG is not monotone step by step; over windows of 50 iterations it must descend.
    window_means = objectives.reshape(8, 50).mean(axis=1)
    assert np.all(np.diff(window_means) < 0)
    assert objectives[-1] < 0.9 * info.options["initial_objective"]


def test_equality_constraints_hold_and_nan_samples_are_ignored():
    truth = piecewise_planar((20, 25), seed=4)
    acq = make_acquisition(truth, ratio=0.2, seed=5, nan_fraction=0.25)
    z, info = l1_tv2(acq, max_iterations=300)
    returned = np.isfinite(acq.values)
    assert np.abs(z.ravel()[acq.indices[returned]] - acq.values[returned]).max() <= 1e-6
    assert info.options["constraint_violation"] <= 1e-6
    assert info.options["samples_used"] == returned.sum()
    assert np.all(np.isfinite(z))
    # A NaN sample is not a constraint: dropping those samples changes nothing.
    kept = Acquisition(shape=acq.shape, indices=acq.indices[returned], values=acq.values[returned],
                       stages=(), sampler="test", ratio_target=0.2)
    z_kept, _ = l1_tv2(kept, max_iterations=300)
    np.testing.assert_allclose(z, z_kept, atol=1e-12)


def test_epsilon_constraint_holds_and_lowers_the_objective():
    truth = piecewise_planar((20, 20), seed=6)
    acq = make_acquisition(truth, ratio=0.25, seed=7)
    exact, info_exact = l1_tv2(acq, max_iterations=500, tol=1e-7)
    loose, info_loose = l1_tv2(acq, epsilon=0.02, max_iterations=500, tol=1e-7)
    gap = np.abs(loose.ravel()[acq.indices] - acq.values)
    assert gap.max() <= 0.02 + 1e-9
    assert gap.max() > 1e-3  # the slack is used
    assert info_loose.objective < info_exact.objective


def test_callback_stops_and_dispatch_names_the_variant():
    truth = piecewise_planar((15, 15))
    acq = make_acquisition(truth)
    seen = []

    def stop_at_seven(iteration, z, record):
        seen.append((iteration, z.shape, record["objective"]))
        return iteration == 7

    depth, info = reconstruct(acq, method="l1-tv2-diag", callback=stop_at_seven, tol=1e-12)
    assert info.method == "l1-tv2-diag" and info.options["variant"] == "L1-diag"
    assert info.iterations == 7 and [s[0] for s in seen] == list(range(1, 8))
    assert info.options["stopped_by_callback"] and not info.converged
    assert len(info.history) == 7 and depth.shape == (15, 15)
    with pytest.raises(TypeError, match="variant is chosen by the method name"):
        reconstruct(acq, method="l1-tv2", variant="L1-diag")


def test_converges_by_tolerance():
    truth = piecewise_planar((16, 16))
    _, info = l1_tv2(make_acquisition(truth), tol=1e-3, max_iterations=5000)
    assert info.converged and info.iterations < 5000
    assert info.history[-1]["relative_change"] < 1e-2


def test_bad_arguments():
    truth = piecewise_planar((10, 10))
    acq = make_acquisition(truth)
    with pytest.raises(ValueError, match="variant"):
        l1_tv2(acq, variant="L2")
    with pytest.raises(ValueError, match="epsilon"):
        l1_tv2(acq, epsilon=-0.1)
    with pytest.raises(ValueError, match="tol"):
        l1_tv2(acq, tol=2.0)
    with pytest.raises(ValueError, match="max_iterations"):
        l1_tv2(acq, max_iterations=0)
    with pytest.raises(ValueError, match="sigma"):
        l1_tv2(acq, sigma=0.0)
    with pytest.raises(ValueError, match="initial must have"):
        l1_tv2(acq, initial=np.zeros((3, 3)))
    with pytest.raises(TypeError, match="callback"):
        l1_tv2(acq, callback=5)
    tiny = Acquisition(shape=(2, 9), indices=np.arange(4), values=np.ones(4), stages=(), sampler="t",
                       ratio_target=0.2)
    with pytest.raises(ValueError, match="at least 3 x 3"):
        l1_tv2(tiny)


@pytest.mark.parametrize("variant", ["L1", "L1-diag"])
def test_solver_kernels_match_the_operator(variant):
    """The solver's fused forward/adjoint are the TV2 operator and its adjoint (float64 mode)."""
    from sparsescan.reconstruct.l1_tv2 import L1TV2Solver

    shape = (9, 13)
    solver = L1TV2Solver(shape, np.array([0, 5]), np.array([0.2, 0.4]), variant=variant, dtype=np.float64)
    op = TV2(shape, variant=variant)
    gen = np.random.default_rng(3)
    z = gen.standard_normal(shape)
    np.testing.assert_allclose(np.concatenate([p.ravel() for p in solver._forward(z)]), op.forward(z), atol=1e-13)
    y = gen.standard_normal(op.shape_out)
    np.testing.assert_allclose(solver._adjoint(op.split(y)), op.adjoint(y), atol=1e-13)


# -- the kernel's iteration -------------------------------------------------------------------------
native = pytest.importorskip("sparsescan._native")
needs_step = pytest.mark.skipif(not hasattr(native, "l1_tv2_step"), reason="the kernel has no l1_tv2_step")


@needs_step
@settings(max_examples=30, deadline=None)
@given(st.integers(3, 23), st.integers(3, 23), st.sampled_from(["L1", "L1-diag"]), st.sampled_from([0.0, 0.01]),
       st.floats(0.05, 0.6), st.integers(0, 2**32 - 1))
def test_the_kernel_s_iterates_are_numpy_s_bit_for_bit(height, width, variant, epsilon, ratio, seed):
    from sparsescan.reconstruct.l1_tv2 import L1TV2Solver

    gen = np.random.default_rng(seed)
    count = max(1, int(ratio * height * width))
    indices = gen.choice(height * width, count, replace=False)
    values = gen.random(count)
    start = gen.random((height, width))
    solvers = [L1TV2Solver((height, width), indices, values, variant=variant, epsilon=epsilon, initial=start,
                           engine=engine) for engine in ("numpy", "native")]
    assert [s.engine for s in solvers] == ["numpy", "native"]
    for _ in range(6):
        records = [s.step() for s in solvers]
        assert records[0]["objective"] == pytest.approx(records[1]["objective"], rel=1e-5, abs=1e-6)
        assert records[0]["relative_change"] == pytest.approx(records[1]["relative_change"], rel=1e-4, abs=1e-9)
    reference, kernel = solvers
    assert np.array_equal(reference.z, kernel.z)
    for a, b in zip(reference.dual, kernel.dual):
        assert np.array_equal(a, b)


@needs_step
def test_both_engines_reconstruct_the_same_depth():
    truth = piecewise_planar((20, 24))
    acq = make_acquisition(truth, ratio=0.25)
    (z_numpy, numpy_info), (z_native, native_info) = (l1_tv2(acq, engine=e) for e in ("numpy", "native"))
    assert np.array_equal(z_numpy, z_native) and numpy_info.iterations == native_info.iterations
    assert (numpy_info.options["engine"], native_info.options["engine"]) == ("numpy", "native")
    assert reconstruct(acq, method="l1-tv2", engine="numpy")[1].options["engine"] == "numpy"
    with pytest.raises(ValueError, match="engine must be one of"):
        l1_tv2(acq, engine="gpu")
    from sparsescan.reconstruct.l1_tv2 import L1TV2Solver

    assert L1TV2Solver((5, 5), [0], [0.5], dtype=np.float64).engine == "numpy"
    with pytest.raises(ValueError, match="engine='native' runs the iteration in float32"):
        L1TV2Solver((5, 5), [0], [0.5], dtype=np.float64, engine="native")


@needs_step
def test_the_kernel_step_refuses_what_does_not_fit():
    z = np.zeros((5, 6), np.float32)
    parts = lambda: [np.zeros((3, 6), np.float32), np.zeros((5, 4), np.float32)]  # noqa: E731
    indices, bounds = np.array([3], np.uint32), np.zeros(1, np.float32)
    step = native.l1_tv2_step
    assert step(z, parts(), indices, bounds, bounds, sigma=10.0, tau=1 / 320) == (0.0, 0.0)
    with pytest.raises(ValueError, match="a list of 2 parts .* or 3"):
        step(z, parts()[:1], indices, bounds, bounds, sigma=10.0, tau=0.1)
    with pytest.raises(ValueError, match="the shapes of z and dual"):
        step(z, [np.zeros((3, 5), np.float32), np.zeros((5, 4), np.float32)], indices, bounds, bounds,
             sigma=10.0, tau=0.1)
    with pytest.raises(ValueError, match="indices must lie in"):
        step(z, parts(), np.array([30], np.uint32), bounds, bounds, sigma=10.0, tau=0.1)
    with pytest.raises(ValueError, match="indices must be in increasing order"):
        step(z, parts(), np.array([7, 3], np.uint32), np.zeros(2, np.float32), np.zeros(2, np.float32),
             sigma=10.0, tau=0.1)
    with pytest.raises(ValueError, match="one bound per index"):
        step(z, parts(), indices, np.zeros(2, np.float32), bounds, sigma=10.0, tau=0.1)
    with pytest.raises(ValueError, match="sigma must be a finite number > 0"):
        step(z, parts(), indices, bounds, bounds, sigma=float("nan"), tau=0.1)
    dual = parts()
    with pytest.raises(ValueError, match="not alias"):
        step(z, [dual[0], dual[0]], indices, bounds, bounds, sigma=10.0, tau=0.1)
    with pytest.raises(TypeError):  # float64 is not the kernel's float32
        step(z.astype(np.float64), parts(), indices, bounds, bounds, sigma=10.0, tau=0.1)
