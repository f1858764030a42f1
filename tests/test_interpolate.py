"""Interpolation baselines and the reconstruct() dispatch."""

import numpy as np
import pytest

from sparsescan.acquisition import Acquisition
from sparsescan.reconstruct import METHODS, reconstruct
from sparsescan.reconstruct.interpolate import sample_pattern


def make_acquisition(truth, indices, *, nan_at=()):
    values = truth.ravel()[indices].astype(float)
    values[list(nan_at)] = np.nan
    return Acquisition(shape=truth.shape, indices=indices, values=values, stages=(), sampler="test",
                       ratio_target=indices.size / truth.size)


def plane(shape, a=0.01, b=-0.004, c=0.5):
    rows, cols = np.indices(shape)
    return c + a * rows + b * cols


def random_indices(shape, count, seed=0):
    return np.random.default_rng(seed).choice(shape[0] * shape[1], count, replace=False)


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_plane_is_reproduced_inside_the_hull(method):
    truth = plane((30, 40))
    corners = np.array([0, 39, 29 * 40, 29 * 40 + 39])
    indices = np.unique(np.concatenate([corners, random_indices(truth.shape, 80)]))
    depth, info = reconstruct(make_acquisition(truth, indices), method=method)
    # With the four corners sampled the hull is the whole frame; both interpolants are exact on
    # planes (Clough-Tocher up to its iterative gradient estimate, hence the looser tolerance).
    np.testing.assert_allclose(depth, truth, atol=1e-9 if method == "linear" else 1e-5)
    assert info.method == method and info.objective is None and info.wall_s >= 0


def test_linear_beats_nearest_on_smooth_surface():
    rows, cols = np.indices((40, 50))
    truth = 0.5 + 0.3 * np.sin(rows / 7.0) * np.cos(cols / 9.0)
    acq = make_acquisition(truth, random_indices(truth.shape, 300, seed=1))
    errors = {m: np.sqrt(np.mean((reconstruct(acq, method=m)[0] - truth) ** 2))
              for m in ("nearest", "linear", "cubic")}
    assert errors["linear"] < 0.8 * errors["nearest"]
    assert errors["cubic"] < errors["linear"]


def test_nearest_fill_outside_hull():
    truth = np.zeros((20, 20))
    # Samples only in the centre block: pixels at the frame's corners lie outside the hull.
    rows, cols = np.meshgrid(np.arange(8, 12), np.arange(8, 12), indexing="ij")
    indices = (rows * 20 + cols).ravel()
    truth.ravel()[indices] = np.arange(indices.size) / indices.size
    depth, _ = reconstruct(make_acquisition(truth, indices), method="linear")
    assert np.all(np.isfinite(depth))
    assert depth[0, 0] == pytest.approx(truth[8, 8])
    assert depth[19, 19] == pytest.approx(truth[11, 11])


@pytest.mark.parametrize("method", ["nearest", "linear", "cubic"])
def test_nan_samples_are_left_out(method):
    truth = plane((25, 25))
    indices = random_indices(truth.shape, 120, seed=2)
    acq = make_acquisition(truth, indices, nan_at=range(0, 120, 7))
    depth, info = reconstruct(acq, method=method)
    assert np.all(np.isfinite(depth))
    assert info.options["samples_used"] == 120 - len(range(0, 120, 7))
    keep = np.isfinite(acq.values)
    np.testing.assert_array_equal(depth.ravel()[indices[keep]], acq.values[keep])


def test_triangulation_is_built_once_per_pattern():
    truth = plane((20, 20))
    indices = random_indices(truth.shape, 60, seed=3)
    first = sample_pattern(make_acquisition(truth, indices))
    # Same pattern, other values and another measurement order: the triangulation is reused.
    second = sample_pattern(make_acquisition(1.0 - truth, indices[::-1].copy()))
    assert first.triangulation is second.triangulation
    other = sample_pattern(make_acquisition(truth, random_indices(truth.shape, 60, seed=4)))
    assert other.triangulation is not first.triangulation


def test_collinear_samples_fall_back_to_nearest():
    truth = plane((10, 10))
    indices = np.array([3 * 10 + c for c in range(0, 10, 2)])  # one row only
    depth, info = reconstruct(make_acquisition(truth, indices), method="linear")
    assert info.options["fallback_nearest"] is True
    np.testing.assert_allclose(depth[0], truth[3, np.array([0, 0, 2, 2, 4, 4, 6, 6, 8, 8])])


def test_callback_called_once():
    truth = plane((10, 10))
    calls = []
    reconstruct(make_acquisition(truth, random_indices(truth.shape, 20)), method="cubic",
                callback=lambda it, z, rec: calls.append((it, z.shape, rec["objective"])))
    assert calls == [(1, (10, 10), None)]


def test_bad_input():
    truth = plane((10, 10))
    acq = make_acquisition(truth, random_indices(truth.shape, 20))
    with pytest.raises(ValueError, match="method must be one of .*'linear'.*'admm-wtct'"):
        reconstruct(acq, method="bilinear")
    with pytest.raises(TypeError, match="acquisition"):
        reconstruct(np.zeros((10, 10)), method="linear")
    with pytest.raises(TypeError, match="takes no options"):
        reconstruct(acq, method="linear", tol=1e-3)
    empty = make_acquisition(truth, np.array([1, 2]), nan_at=[0, 1])
    with pytest.raises(ValueError, match="no returned sample"):
        reconstruct(empty, method="nearest")
    assert set(METHODS) == {"nearest", "linear", "cubic", "biharmonic", "morphological", "l1-tv2", "l1-tv2-diag",
                            "admm-wt", "admm-wtct"}


def test_nearest_is_the_closest_sample():
    truth = np.random.default_rng(7).random((17, 23))
    indices = random_indices(truth.shape, 25, seed=8)
    depth, _ = reconstruct(make_acquisition(truth, indices), method="nearest")
    rows, cols = np.divmod(indices, 23)
    pixel_rows, pixel_cols = np.indices(truth.shape)
    squared = (pixel_rows[..., None] - rows) ** 2 + (pixel_cols[..., None] - cols) ** 2
    # Every pixel takes the value of a sample at the minimum distance (ties may go either way).
    chosen = np.array([np.flatnonzero(truth.ravel()[indices] == v)[0] for v in depth.ravel()])
    np.testing.assert_array_equal(squared.reshape(-1, 25)[np.arange(depth.size), chosen],
                                  squared.reshape(-1, 25).min(axis=1))
