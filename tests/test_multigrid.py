"""The harmonic fill's multigrid-preconditioned CG: symmetric operators, exact Galerkin coarsening,
convergence to the exact harmonic interpolant at a rate no hole's width slows."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from hypothesis import given, settings, strategies as st

from sparsescan.reconstruct.multigrid import Hierarchy, fine_level, harmonic_fill, right_hand_side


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
    prolonged = Hierarchy._prolong(u, fine)
    galerkin = Hierarchy._restrict(fine.apply(prolonged), coarse.shape)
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
