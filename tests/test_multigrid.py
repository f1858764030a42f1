"""The harmonic fill's multigrid-preconditioned CG: symmetric operators, exact Galerkin coarsening,
convergence to the exact harmonic interpolant at a rate no hole's width slows."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from hypothesis import given, settings, strategies as st

from sparsescan.reconstruct.multigrid import (Hierarchy, block_sums, fine_level, harmonic_fill, repeated_blocks,
                                              right_hand_side)


def random_constraints(shape, share, seed):
    rng = np.random.default_rng(seed)
    constrained = rng.random(shape) < share
    constrained.flat[rng.integers(constrained.size)] = True
    return constrained


def exact_harmonic(values, constrained):
    """The harmonic interpolant by a sparse LU of the free pixels' system (the reference)."""
    height, width = constrained.shape

    def path(n):
        ones = np.ones(n)
        return sp.diags([-ones[:-1], np.r_[1.0, 2 * np.ones(max(n - 2, 0)), 1.0][:n], -ones[:-1]], [-1, 0, 1])

    laplacian = (sp.kron(sp.eye(height), path(width)) + sp.kron(path(height), sp.eye(width))).tocsr()
    free = ~constrained.ravel()
    out = np.where(constrained, values, 0.0).ravel()
    out[free] = spl.spsolve(laplacian[free][:, free].tocsc(), -(laplacian[free][:, ~free] @ out[~free]))
    return out.reshape(constrained.shape)


shapes = st.tuples(st.integers(2, 23), st.integers(2, 23))


@settings(max_examples=60, deadline=None)
@given(shape=shapes, share=st.floats(0.02, 0.6), seed=st.integers(0, 2**31), depth=st.integers(0, 3))
def test_every_level_operator_is_symmetric(shape, share, seed, depth):
    level = fine_level(random_constraints(shape, share, seed))
    for _ in range(depth):
        level = level.coarsened()
    rng = np.random.default_rng(seed + 1)
    u, v = (np.where(level.active, rng.standard_normal(level.shape), 0.0) for _ in range(2))
    assert np.vdot(level.apply(u), v) == pytest.approx(np.vdot(u, level.apply(v)), rel=1e-12, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(shape=shapes, share=st.floats(0.02, 0.6), seed=st.integers(0, 2**31))
def test_the_coarse_operator_is_the_galerkin_product_of_the_aggregation(shape, share, seed):
    fine = fine_level(random_constraints(shape, share, seed))
    coarse = fine.coarsened()
    u = np.where(coarse.active, np.random.default_rng(seed).standard_normal(coarse.shape), 0.0)
    prolonged = np.where(fine.active, repeated_blocks(u, fine.shape), 0.0)
    galerkin = block_sums(fine.apply(prolonged), coarse.shape)
    np.testing.assert_allclose(np.where(coarse.active, galerkin, 0.0), coarse.apply(u), atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(shape=st.tuples(st.integers(8, 40), st.integers(8, 40)), seed=st.integers(0, 2**31))
def test_the_v_cycle_is_symmetric_so_it_may_precondition_cg(shape, seed):
    level = fine_level(random_constraints(shape, 0.05, seed))
    hierarchy = Hierarchy(level)
    rng = np.random.default_rng(seed)
    r1, r2 = (np.where(level.active, rng.standard_normal(shape), 0.0) for _ in range(2))
    assert np.vdot(hierarchy.v_cycle(r1), r2) == pytest.approx(np.vdot(r1, hierarchy.v_cycle(r2)), rel=1e-9)
    assert np.vdot(hierarchy.v_cycle(r1), r1) > 0  # and positive definite


@pytest.mark.parametrize("shape, share", [((40, 50), 0.1), ((97, 131), 0.01), ((64, 64), 0.002)])
def test_the_fill_converges_to_the_exact_harmonic_interpolant(shape, share):
    constrained = random_constraints(shape, share, 3)
    values = np.where(constrained, np.random.default_rng(4).random(shape), 0.0)
    exact = exact_harmonic(values, constrained)
    errors = []
    for tolerance in (1e-2, 1e-4, 1e-8):
        dense, steps, relative = harmonic_fill(values, constrained, tolerance=tolerance)
        assert relative <= tolerance and steps <= 40
        errors.append(np.abs(dense - exact).max())
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-6
    assert np.array_equal(dense[constrained], values[constrained])


def test_the_steps_do_not_grow_with_the_width_of_a_hole():
    steps = []
    for side in (32, 64, 128, 256):
        constrained = np.zeros((side, side), dtype=bool)
        constrained[0, :] = constrained[-1, :] = True  # one hole the whole width of the image
        values = np.where(constrained, np.linspace(0, 1, side)[None, :], 0.0)
        _, used, _ = harmonic_fill(values, constrained, tolerance=1e-8)
        steps.append(used)
    assert max(steps) <= min(steps) + 6, steps


def test_constraints_of_one_value_give_that_value_everywhere_and_b_holds_the_neighbours():
    constrained = random_constraints((20, 30), 0.05, 9)
    values = np.where(constrained, 0.25, 0.0)
    dense, _, _ = harmonic_fill(values, constrained, tolerance=1e-10)
    np.testing.assert_allclose(dense, 0.25, atol=1e-9)
    b = right_hand_side(values, constrained)
    assert (b[constrained] == 0).all() and b.max() <= 4 * 0.25


# The same solve in the Rust kernel (native/kernel/src/multigrid.rs), sparsescan._native.harmonic_fill.
try:
    from sparsescan._native import harmonic_fill as native_harmonic_fill
except ImportError:
    native_harmonic_fill = None
native = pytest.mark.skipif(native_harmonic_fill is None, reason="sparsescan._native has no harmonic_fill")


def holey_constraints(shape, share, seed, hole):
    """A random pattern with, when ``hole`` is set, a random rectangle of it left unsampled."""
    constrained = random_constraints(shape, share, seed)
    if hole:
        rng = np.random.default_rng(seed + 1)
        top, left = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        bottom, right = top + rng.integers(1, shape[0] + 1), left + rng.integers(1, shape[1] + 1)
        constrained[top:bottom, left:right] = False
        if not constrained.any():
            constrained.flat[0] = True
    return constrained


@native
@settings(max_examples=80, deadline=None)
@given(shape=st.tuples(st.integers(1, 40), st.integers(1, 40)), share=st.floats(0.003, 0.5),
       seed=st.integers(0, 2**31), hole=st.booleans())
def test_the_native_solve_agrees_with_the_numpy_reference(shape, share, seed, hole):
    constrained = holey_constraints(shape, share, seed, hole)
    values = np.where(constrained, np.random.default_rng(seed + 2).random(shape), 0.0)
    reference, reference_steps, reference_relative = harmonic_fill(values, constrained, tolerance=1e-10,
                                                                   max_iterations=200)
    indices = np.flatnonzero(constrained)
    ours, steps, relative = native_harmonic_fill(indices, values.ravel()[indices], shape, tolerance=1e-10,
                                                 max_iterations=200)
    assert ours.shape == shape and ours.dtype == np.float64
    assert relative <= 1e-10 and reference_relative <= 1e-10
    # The same algorithm from the same start (the mean): the same steps but for rounding.
    assert abs(steps - reference_steps) <= 1, (steps, reference_steps)
    assert np.abs(ours - reference).max() < 1e-8
    np.testing.assert_array_equal(ours.ravel()[indices], values.ravel()[indices])


@native
def test_the_native_solve_starts_from_start_and_stops_at_the_step_limit():
    constrained = random_constraints((60, 70), 0.01, 5)
    values = np.where(constrained, np.random.default_rng(6).random(constrained.shape), 0.0)
    indices = np.flatnonzero(constrained)
    exact, _, _ = native_harmonic_fill(indices, values.ravel()[indices], constrained.shape, tolerance=1e-12,
                                       max_iterations=200)
    _, steps, relative = native_harmonic_fill(indices, values.ravel()[indices], constrained.shape, start=exact)
    assert steps == 0 and relative <= 1e-5
    _, steps, relative = native_harmonic_fill(indices, values.ravel()[indices], constrained.shape,
                                              tolerance=1e-12, max_iterations=2)
    assert steps == 2 and relative > 1e-12


@native
@pytest.mark.parametrize(("arguments", "options", "message"), [
    (([16], [0.1], (4, 4)), {}, r"indices must lie in \[0, 16\)"),
    (([-1], [0.1], (4, 4)), {}, "indices must lie in"),
    (([3, 3], [0.1, 0.2], (4, 4)), {}, "indices must not repeat"),
    (([0, 1], [0.1], (4, 4)), {}, "indices and values must have the same length"),
    (([], [], (4, 4)), {}, "indices must hold at least one sample"),
    (([1], [np.nan], (4, 4)), {}, "values must be finite"),
    (([1], [0.1], (4, 4)), {"tolerance": 0.0}, "tolerance must be"),
    (([1], [0.1], (4, 4)), {"tolerance": -1e-5}, "tolerance must be"),
    (([1], [0.1], (4, 4)), {"tolerance": float("nan")}, "tolerance must be"),
    (([1], [0.1], (4, 4)), {"max_iterations": 0}, "max_iterations must be"),
    (([1], [0.1], (4, 4)), {"max_iterations": 5000}, "max_iterations must be"),
    (([0], [0.1], (0, 4)), {}, "size must be"),
    (([0], [0.1], (4, 0)), {}, "size must be"),
    (([0], [0.1], (2**40, 2**40)), {}, "size must be"),
    (([1], [0.1], (4, 4)), {"start": np.zeros((4, 5))}, r"start must have shape \(H, W\) = \(4, 4\)"),
    (([1], [0.1], (4, 4)), {"start": np.zeros(16)}, "start must have shape"),
    (([1], [0.1], (4, 4)), {"start": np.full((4, 4), np.inf)}, "start must be finite"),
])
def test_the_native_solve_refuses_bad_arguments_naming_them(arguments, options, message):
    with pytest.raises(ValueError, match=message):
        native_harmonic_fill(*arguments, **options)


def holey_acquisition():
    """A 64 x 64 grid pattern with its left half left out: half of the 16 x 16 tiles are empty."""
    from sparsescan.acquisition import Acquisition
    rows, cols = np.mgrid[0:64:3, 0:64:3]
    indices = (rows * 64 + cols).ravel()
    indices = indices[indices % 64 >= 32]
    values = 0.2 + 0.001 * (indices % 64) + 0.002 * (indices // 64) + 0.05 * (indices % 7 == 0)
    return Acquisition(shape=(64, 64), indices=indices, values=values, stages=(), sampler="test", ratio_target=0.1)


@native
def test_biharmonic_fills_holes_natively_and_agrees_with_numpy():
    from sparsescan.reconstruct.biharmonic import HOLE_TOLERANCE, biharmonic
    acq = holey_acquisition()
    ours, info = biharmonic(acq, engine="native")
    reference, reference_info = biharmonic(acq, engine="numpy")
    assert (info.options["fill"], reference_info.options["fill"]) == ("harmonic", "harmonic")
    assert (info.options["engine"], reference_info.options["engine"]) == ("native", "numpy")
    assert info.options["residual"] <= HOLE_TOLERANCE and reference_info.options["residual"] <= HOLE_TOLERANCE
    # Both to a relative residual of 1e-5, from different starts (the mean, the cascade's fill).
    assert np.abs(ours - reference).max() < 1e-4
    np.testing.assert_array_equal(ours.ravel()[acq.indices], acq.values)


def test_an_extension_without_harmonic_fill_fills_holes_in_numpy(monkeypatch):
    from sparsescan.reconstruct import biharmonic as module
    monkeypatch.setattr(module, "_native_harmonic", None)
    acq = holey_acquisition()
    dense, info = module.biharmonic(acq)
    assert info.options["fill"] == "harmonic" and info.options["engine"] == "numpy"
    reference, _ = module.biharmonic(acq, engine="numpy")
    np.testing.assert_array_equal(dense, reference)


@native
def test_biharmonic_native_and_numpy_agree_on_an_oracle_frame(data_dir):
    from sparsescan.data import load_scene
    from sparsescan.metrics import score
    from sparsescan.reconstruct.biharmonic import biharmonic
    from sparsescan.sampling import sample
    scene = load_scene("middlebury/2006/Monopoly", data_dir=data_dir)
    acq = sample(scene, "oracle", ratio=0.1, rng=0)
    ours, info = biharmonic(acq, engine="native")
    reference, _ = biharmonic(acq, engine="numpy")
    assert info.options["fill"] == "harmonic"
    assert np.abs(ours - reference).max() < 1e-3
    assert score(ours, scene)["psnr_db"] == pytest.approx(score(reference, scene)["psnr_db"], abs=0.02)
