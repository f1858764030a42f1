"""The real-time biharmonic reconstructor: exact minimiser in the limit, samples kept, any pattern."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from sparsescan.acquisition import Acquisition
from sparsescan.reconstruct.biharmonic import (biharmonic, biharmonic_fill, conjugate_gradient, curvature_weights,
                                               resolve_engine)


def acquisition(shape, indices, values):
    return Acquisition(shape=shape, indices=np.asarray(indices), values=np.asarray(values, dtype=float), stages=(),
                       sampler="test", ratio_target=0.1)


def laplacian_matrix(height, width):
    def forward(n):
        return sparse.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    dy = sparse.kron(forward(height), sparse.eye(width))
    dx = sparse.kron(sparse.eye(height), forward(width))
    return (dy.T @ dy + dx.T @ dx).tocsr()


def exact_minimiser(shape, indices, values, edge=None):
    """argmin sum w (L z)^2 with z fixed at the samples, by sparse LU (the reference)."""
    laplacian = laplacian_matrix(*shape)
    known = np.zeros(shape[0] * shape[1], dtype=bool)
    known[indices] = True
    z = np.zeros(known.size)
    z[indices] = values
    weights = np.ones(known.size) if edge is None else curvature_weights(
        z.reshape(shape), known.reshape(shape), edge).ravel()
    system = (laplacian @ sparse.diags(weights) @ laplacian).tocsr()
    free = ~known
    z[free] = sparse_linalg.spsolve(system[free][:, free].tocsc(), -system[free][:, known] @ z[known])
    return z.reshape(shape)


def scene(shape, ratio, seed):
    rng = np.random.default_rng(seed)
    r, c = np.indices(shape)
    depth = np.where(r + 0.5 * c < shape[0] * 0.8, 0.3 + 0.002 * r + 0.001 * c, 0.7 - 0.001 * r)
    indices = rng.choice(depth.size, size=max(3, int(ratio * depth.size)), replace=False)
    return depth, indices, depth.ravel()[indices]


@pytest.mark.parametrize("edge", [None, 0.01])
@pytest.mark.parametrize("shape", [(40, 50), (37, 29)])
def test_converges_to_the_exact_minimiser(shape, edge):
    depth, indices, values = scene(shape, 0.1, 0)
    exact = exact_minimiser(shape, indices, values, edge)
    errors = [np.abs(biharmonic_fill(shape, indices, values, iterations=n, edge=edge, dtype=np.float64)[0]
                     - exact).max() for n in (2, 10, 300)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6
    # The default (10 steps per level, float32) is already about as close to the truth as the limit.
    default, _ = biharmonic(acquisition(shape, indices, values), edge=edge)
    assert np.mean((default - depth) ** 2) < 1.2 * np.mean((exact - depth) ** 2)


def test_curvature_weights_fall_at_jumps_between_adjacent_samples():
    values = np.array([[0.1, 0.1, 0.5, 0.0], [0.1, 0.0, 0.0, 0.9]])
    constrained = np.array([[True, True, True, False], [True, False, False, True]])
    weights = curvature_weights(values, constrained, 0.1)
    np.testing.assert_allclose(weights, [[1, 1 / 17, 1 / 17, 1], [1, 1, 1, 1]])


def test_conjugate_gradient_never_raises_the_energy():
    shape = (30, 30)
    _, indices, values = scene(shape, 0.15, 1)
    free = np.ones(shape)
    free.ravel()[indices] = 0
    start = np.zeros(shape)
    start.ravel()[indices] = values
    laplacian = laplacian_matrix(*shape)

    def energy(z):
        return float(np.sum((laplacian @ z.ravel()) ** 2))

    energies = [energy(conjugate_gradient(start.copy(), free, n)[0]) for n in range(0, 30, 3)]
    assert all(later <= earlier * (1 + 1e-12) for earlier, later in zip(energies, energies[1:]))
    assert energies[-1] < 0.5 * energies[0]


@settings(max_examples=30, deadline=None)
@given(height=st.integers(1, 40), width=st.integers(1, 40), ratio=st.floats(0.0, 1.0), seed=st.integers(0, 2**32))
def test_keeps_every_sample_and_fills_every_pixel(height, width, ratio, seed):
    rng = np.random.default_rng(seed)
    count = max(1, int(ratio * height * width))
    indices = rng.choice(height * width, size=count, replace=False)
    values = rng.random(count)
    dense, info = biharmonic(acquisition((height, width), indices, values))
    assert dense.shape == (height, width) and dense.dtype == np.float64
    assert np.all(np.isfinite(dense))
    np.testing.assert_array_equal(dense.ravel()[indices], values)
    assert info.options["samples_used"] == count


def test_a_constant_is_reproduced_and_no_returns_are_left_out():
    indices = np.array([3, 50, 77, 120, 200])
    values = np.array([0.4, 0.4, np.nan, 0.4, 0.4])
    dense, info = biharmonic(acquisition((15, 16), indices, values))
    np.testing.assert_allclose(dense, 0.4, atol=1e-6)
    assert info.options["samples_used"] == 4


def test_planes_are_reproduced_away_from_the_border():
    shape = (60, 60)
    r, c = np.indices(shape)
    plane = 0.2 + 0.003 * r + 0.002 * c
    indices = np.flatnonzero((r % 3 == 0) & (c % 3 == 0))
    dense, _ = biharmonic(acquisition(shape, indices, plane.ravel()[indices]))
    np.testing.assert_allclose(dense[10:-10, 10:-10], plane[10:-10, 10:-10], atol=1e-4)


def test_beats_linear_on_a_slanted_scene():
    from sparsescan.reconstruct.interpolate import interpolate_linear
    shape = (60, 70)
    depth, indices, values = scene(shape, 0.1, 2)
    acq = acquisition(shape, indices, values)
    ours, _ = biharmonic(acq)
    linear, _ = interpolate_linear(acq)
    assert np.mean((ours - depth) ** 2) < np.mean((linear - depth) ** 2)


@pytest.mark.parametrize(("indices", "values", "error", "message"), [
    ([1, 2], [np.nan, np.nan], ValueError, "no returned sample"),
    ([1, 1], [0.1, 0.2], ValueError, "must not repeat"),
    ([1, 400], [0.1, 0.2], ValueError, "must lie in"),
])
def test_refuses_bad_acquisitions(indices, values, error, message):
    with pytest.raises(error, match=message):
        biharmonic(acquisition((10, 10), indices, values))


def test_refuses_bad_options():
    acq = acquisition((10, 10), [1, 2], [0.1, 0.2])
    with pytest.raises(ValueError, match="iterations"):
        biharmonic(acq, iterations=0)
    with pytest.raises(TypeError, match="callback"):
        biharmonic(acq, callback=3)
    with pytest.raises(TypeError, match="acquisition"):
        biharmonic("frame")


def test_callback_gets_the_result_once():
    calls = []
    dense, _ = biharmonic(acquisition((10, 10), [1, 2, 50], [0.1, 0.2, 0.3]),
                          callback=lambda i, z, record: calls.append((i, z, record)))
    assert len(calls) == 1 and calls[0][0] == 1 and calls[0][1] is dense and calls[0][2]["objective"] is None


native = pytest.mark.skipif(resolve_engine(None) != "native", reason="sparsescan._native has no biharmonic_fill")


@native
@settings(max_examples=30, deadline=None)
@given(height=st.integers(1, 50), width=st.integers(1, 50), ratio=st.floats(0.0, 0.6), seed=st.integers(0, 2**32),
       edge=st.sampled_from([None, 0.01, 0.1]), iterations=st.integers(1, 12))
@example(height=43, width=13, ratio=0.107421875, seed=203, edge=0.01, iterations=12)  # 1.1e-3 apart
def test_native_kernel_agrees_with_the_numpy_reference(height, width, ratio, seed, edge, iterations):
    rng = np.random.default_rng(seed)
    count = int(ratio * height * width)
    # With a handful of samples the coarse levels are nearly singular (a surface extrapolated far
    # from two or three points), and float32 rounding in another order moves a few unconverged CG
    # iterates by up to 1e-2: seen in 3 of 1,500 such draws, never in 4,000 with 16 samples or
    # more. Those patterns are checked at convergence below.
    assume(count >= 16)
    indices = rng.choice(height * width, size=count, replace=False)
    values = np.where(rng.random(count) < 0.3, 0.8, 0.2) + 0.05 * rng.random(count)
    acq = acquisition((height, width), indices, values)
    ours, info = biharmonic(acq, edge=edge, iterations=iterations, engine="native")
    reference, reference_info = biharmonic(acq, edge=edge, iterations=iterations, engine="numpy")
    assert info.options["fill"] == reference_info.options["fill"]
    if info.options["fill"] == "biharmonic":  # the native harmonic fill runs no cascade
        assert info.options["levels"] == reference_info.options["levels"]
    # Same operations in float32, summed in another order: equal to float32 rounding, amplified by
    # the CG steps; on a thin image with few samples a row (43 x 13, 60 samples, the example
    # above) the two engines' unconverged iterates end 1.1e-3 apart.
    np.testing.assert_allclose(ours, reference, atol=2e-3)
    np.testing.assert_array_equal(ours.ravel()[indices], values)


@native
def test_native_kernel_agrees_at_convergence_on_nearly_singular_patterns():
    # Two adjacent samples on a 1 x 21 image: the surface is extrapolated to the whole row.
    acq = acquisition((1, 21), [9, 10], [0.81559157, 0.22116632])
    ours, _ = biharmonic(acq, edge=None, iterations=200, engine="native")
    reference, _ = biharmonic(acq, edge=None, iterations=200, engine="numpy")
    np.testing.assert_allclose(ours, reference, atol=1e-4)


@native
def test_native_kernel_agrees_on_a_real_frame(art_full):
    from sparsescan.sampling import sample
    acq = sample(art_full, "knn", ratio=0.1, rng=0)
    ours, _ = biharmonic(acq, engine="native")
    reference, _ = biharmonic(acq, engine="numpy")
    assert np.abs(ours - reference).max() < 1e-3


@native
@pytest.mark.parametrize(("arguments", "options", "message"), [
    (([0], [0.1], (2**40, 2**40)), {}, "size must be"),
    (([0], [0.1], (0, 4)), {}, "size must be"),
    (([0, 1], [0.1], (4, 4)), {}, "same length"),
    (([], [], (4, 4)), {}, "at least one sample"),
    (([16], [0.1], (4, 4)), {}, "indices must lie in"),
    (([1], [np.nan], (4, 4)), {}, "values must be finite"),
    (([1], [0.1], (4, 4)), {"iterations": 0}, "iterations must be"),
    (([1], [0.1], (4, 4)), {"edge": -1.0}, "edge must be"),
])
def test_native_binding_refuses_bad_input(arguments, options, message):
    from sparsescan import _native
    with pytest.raises(ValueError, match=message):
        _native.biharmonic_fill(*arguments, **options)


def test_engine_is_checked():
    with pytest.raises(ValueError, match="engine"):
        biharmonic(acquisition((10, 10), [1, 2], [0.1, 0.2]), engine="gpu")


def test_registered_as_a_reconstructor_with_checked_options():
    from sparsescan import reconstruct
    acq = acquisition((12, 12), [0, 11, 132, 143, 70], [0.1, 0.2, 0.3, 0.4, 0.25])
    depth, info = reconstruct(acq, method="biharmonic", iterations=3, engine="numpy")
    direct, _ = biharmonic(acq, iterations=3, engine="numpy")
    assert info.method == "biharmonic" and info.options["iterations"] == 3
    np.testing.assert_array_equal(depth, direct)
    with pytest.raises(ValueError, match="iterations"):
        reconstruct(acq, method="biharmonic", iterations=0)
    with pytest.raises(TypeError, match="biharmonic"):
        reconstruct(acq, method="biharmonic", tol=0.1)


@pytest.mark.parametrize("shape", [(40, 50), (37, 29)])
def test_the_harmonic_cascade_converges_to_the_exact_harmonic_interpolant(shape):
    depth, indices, values = scene(shape, 0.1, 1)
    laplacian = laplacian_matrix(*shape)
    known = np.zeros(depth.size, dtype=bool)
    known[indices] = True
    exact = np.zeros(depth.size)
    exact[indices] = values
    exact[~known] = sparse_linalg.spsolve(laplacian[~known][:, ~known].tocsc(),
                                          -laplacian[~known][:, known] @ exact[known])
    errors = [np.abs(biharmonic_fill(shape, indices, values, iterations=n, order=1, dtype=np.float64)[0].ravel()
                     - exact).max() for n in (2, 10, 300)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6


def test_large_holes_are_detected_and_filled_harmonically():
    from sparsescan.reconstruct.biharmonic import has_sparse_regions
    shape = (64, 64)
    rows, cols = np.mgrid[0:64:3, 0:64:3]
    grid = (rows * 64 + cols).ravel()
    assert not has_sparse_regions(shape, grid)
    # The same grid with its left half left out: half of the tiles are empty.
    half = grid[grid % 64 >= 32]
    assert has_sparse_regions(shape, half)
    values = 0.2 + 0.001 * (half % 64)
    _, auto = biharmonic(acquisition(shape, half, values), engine="numpy")
    _, off = biharmonic(acquisition(shape, half, values), engine="numpy", holes="off")
    _, full = biharmonic(acquisition(shape, grid, 0.2 + 0.001 * (grid % 64)), engine="numpy")
    assert (auto.options["fill"], off.options["fill"], full.options["fill"]) == ("harmonic", "biharmonic",
                                                                                 "biharmonic")
    with pytest.raises(ValueError, match="holes"):
        biharmonic(acquisition(shape, half, values), holes="always")
    # The hole fill stops at the residual asked for: a looser one, in fewer steps, not as near.
    for engine in ("numpy", resolve_engine(None)):
        tight = biharmonic(acquisition(shape, half, values), engine=engine)
        loose = biharmonic(acquisition(shape, half, values), engine=engine, hole_tolerance=1e-2)
        assert loose[1].options["residual"] <= 1e-2 < tight[1].options["hole_tolerance"] * 1e4
        assert tight[1].options["residual"] <= 1e-5
        assert loose[1].options["multigrid_steps"] < tight[1].options["multigrid_steps"]
        assert 0 < np.abs(loose[0] - tight[0]).max() < 0.1
    for bad in (0.0, 1.0, -1e-3):
        with pytest.raises(ValueError, match="hole_tolerance"):
            biharmonic(acquisition(shape, half, values), hole_tolerance=bad)


def test_a_sparse_region_without_an_empty_tile_is_detected():
    from sparsescan.reconstruct.biharmonic import has_sparse_regions, sparse_tile_share
    shape = (96, 96)  # 4 x 4 tiles of 24 x 24
    rows, cols = np.mgrid[0:96:2, 0:96:2]
    dense = (rows * 96 + cols).ravel()
    # One tile keeps a sixth of its samples: none is empty, one holds under a quarter of the mean.
    corner = (dense // 96 < 24) & (dense % 96 < 24)
    thinned = np.concatenate([dense[~corner], dense[corner][::6]])
    assert sparse_tile_share(shape, thinned) == 1 / 16
    assert has_sparse_regions(shape, thinned) and not has_sparse_regions(shape, dense)
    # A third of them is not sparse (about 0.35 of the mean).
    assert not has_sparse_regions(shape, np.concatenate([dense[~corner], dense[corner][::3]]))


@settings(max_examples=40, deadline=None)
@given(st.floats(0.02, 0.5), st.integers(0, 2**32 - 1), st.sampled_from([(370, 463), (120, 200), (30, 500)]))
def test_grid_and_dense_random_patterns_have_no_sparse_region(ratio, seed, shape):
    from sparsescan.reconstruct.biharmonic import has_sparse_regions
    from sparsescan.sampling.kernel.grid import grid_pattern
    assert not has_sparse_regions(shape, grid_pattern(shape, ratio)[2])
    # Uniform random at >= 10 %: a 24 x 24 tile holds >= 57.6 samples on average, and one below a
    # quarter of that is 6 standard deviations out.
    random = np.flatnonzero(np.random.default_rng(seed).random(shape[0] * shape[1]) < max(ratio, 0.1))
    assert not has_sparse_regions(shape, random)
