"""The KITTI depth-completion protocol: the PNG format, the devkit's hole filling and scoring,
`sparsescan complete`, Ku et al.'s baseline, the visibility test, and the semi-dense ground truth
of the shared raw drive."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sparsescan.cli import main
from scipy import ndimage

from sparsescan.completion import CAMERA_PLANE_DEFAULTS, TOP_REACH, complete_depth, prepare_scan, sparse_depth_scene
from sparsescan.data.kitti_depth_png import (MAX_DEPTH_M, encode_depth_png, read_depth_png_m,
                                             write_depth_png)
from sparsescan.metrics import DEVKIT_INVALID_M, devkit_fill, devkit_score, field_metrics
from sparsescan.reconstruct.morphological import _fill_surface, blend_surfaces, morphological_fill
from sparsescan.visibility import hidden_returns

DRIVE = "kitti/raw/2011_09_26/2011_09_26_drive_0009_sync"


def _sparse_planes(shape=(40, 60), density=0.1, seed=0):
    """A slanted floor with a box in front: metres, NaN where no return."""
    rng = np.random.default_rng(seed)
    rows, cols = np.indices(shape)
    truth = 10.0 + 0.05 * cols + 0.1 * rows
    truth[10:25, 20:35] = 4.0
    sparse = np.where(rng.random(shape) < density, truth, np.nan)
    return sparse, truth


# ---- the PNG format

depth_maps = hnp.arrays(np.float64, st.tuples(st.integers(1, 12), st.integers(1, 12)),
                        elements=st.one_of(st.just(np.nan), st.floats(0.0, MAX_DEPTH_M)))


@settings(max_examples=40, deadline=None)
@given(depth_maps)
def test_png_round_trip_keeps_holes_and_rounds_to_1_256_m(tmp_path_factory, depth):
    path = tmp_path_factory.mktemp("png") / "d.png"
    write_depth_png(path, depth)
    back = read_depth_png_m(path)
    assert np.array_equal(np.isnan(back), np.isnan(depth))
    known = ~np.isnan(depth)
    # Round to the nearest 1/256 m; a measured depth never reads back as "no data".
    assert np.all(np.abs(back[known] - depth[known]) <= np.maximum(0.5 / 256, depth[known] < 1 / 512) + 1e-12)
    assert np.all(back[known] >= 1 / 256)


def test_png_values_are_metres_times_256():
    encoded = encode_depth_png(np.array([[1.0, np.nan], [255.0, 0.001]]))
    assert encoded.tolist() == [[256, 0], [65280, 1]]


@pytest.mark.parametrize("bad", [np.array([[-1.0]]), np.array([[np.inf]]), np.array([[300.0]]), np.zeros(3)])
def test_png_refuses_what_the_format_cannot_hold(bad):
    with pytest.raises(ValueError, match="depth_m"):
        encode_depth_png(bad)


# ---- the devkit's hole filling and scores

def test_devkit_fill_by_hand():
    nan = np.nan
    estimate = np.array([[nan, nan, nan, nan, nan, nan],
                         [nan, 2.0, nan, nan, 5.0, nan],
                         [nan, nan, nan, nan, nan, nan],
                         [1.0, nan, 3.0, nan, nan, nan],
                         [nan, nan, nan, nan, nan, nan]])
    filled = devkit_fill(estimate)
    # Row 1: the leading gap takes the first value, the inner gap the nearer (smaller) of its two
    # ends -- the devkit's std::min --, the trailing gap the last value. Row 0, above the first
    # row with values, takes it; row 4 below the last takes that; row 2, wholly empty between
    # two rows with values, stays the devkit's invalid -1 m.
    assert filled.tolist() == [[2, 2, 2, 2, 5, 5], [2, 2, 2, 2, 5, 5], [-1] * 6, [1, 1, 3, 3, 3, 3],
                               [1, 1, 3, 3, 3, 3]]
    assert devkit_fill(np.full((2, 3), np.nan)).tolist() == [[DEVKIT_INVALID_M] * 3] * 2


@settings(max_examples=50, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 8), st.integers(1, 8)),
                  elements=st.one_of(st.just(np.nan), st.floats(0.5, 80.0))))
def test_devkit_fill_keeps_values_and_fills_within_their_range(estimate):
    known = np.isfinite(estimate)
    if not known.any():
        return
    filled = devkit_fill(estimate)
    assert np.array_equal(filled[known], estimate[known])
    rows = np.flatnonzero(known.any(axis=1))
    between_empty = np.zeros(estimate.shape[0], bool)
    between_empty[rows[0]:rows[-1] + 1] = ~known.any(axis=1)[rows[0]:rows[-1] + 1]
    assert np.all(filled[between_empty] == DEVKIT_INVALID_M)
    rest = filled[~between_empty]
    assert rest.min() >= estimate[known].min() and rest.max() <= estimate[known].max()
    # Each filled pixel of a row with values is one of the two nearest values of its row, the
    # nearer of them where there are two.
    for row in rows:
        values = estimate[row]
        for column in np.flatnonzero(~known[row]):
            left = values[:column][known[row, :column]]
            right = values[column + 1:][known[row, column + 1:]]
            ends = [side for side in (left[-1] if left.size else None, right[0] if right.size else None)
                    if side is not None]
            assert filled[row, column] == min(ends)


def test_devkit_score_fills_holes_and_reports_the_unfilled_variant():
    truth = np.full((4, 4), 10.0)
    estimate = np.full((4, 4), np.nan)
    estimate[:, :2] = 10.0
    estimate[:, 2:] = np.nan
    estimate[0, 3] = 12.0
    score = devkit_score(estimate, truth)
    # Filled: row 0's gap at column 2 takes the nearer end, 10 m, so only the 12 m pixel is off (by
    # 2 m); this library's earlier fill (the farther end) put 12 m there too.
    assert score["pixels_scored"] == 16 and score["density"] == pytest.approx(9 / 16)
    assert score["rmse_mm"] == pytest.approx(1000 * np.sqrt(4 / 16))
    assert score["unfilled"]["pixels_scored"] == 9
    assert score["unfilled"]["mae_mm"] == pytest.approx(1000 * 2 / 9)
    assert score["unfilled"] == field_metrics(estimate, truth, mask=np.isfinite(estimate))


def test_devkit_score_refuses_an_empty_estimate_or_truth():
    with pytest.raises(ValueError, match="estimate_m has no pixel"):
        devkit_score(np.zeros((2, 2)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="truth_m has no pixel"):
        devkit_score(np.ones((2, 2)), np.full((2, 2), np.nan))


# ---- the visibility test

def test_a_return_seen_through_a_foreground_surface_is_hidden_and_the_edge_is_kept():
    depth = np.full((21, 21), np.nan)
    depth[:, :] = 30.0                 # a wall
    depth[5:16, 5:16] = 5.0            # an occluder in front of it
    depth[10, 10] = 30.0               # the wall seen through the occluder (parallax)
    depth[::2, ::3] = np.nan           # sparse, as a scan is
    hidden = hidden_returns(depth)
    assert hidden[10, 10]
    assert hidden.sum() == 1           # the wall beside the occluder's edges stays


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 10), st.integers(1, 10)),
                  elements=st.one_of(st.just(np.nan), st.floats(1.0, 50.0))), st.integers(1, 5))
def test_hidden_returns_are_returns_with_nearer_ones_on_two_sides(depth, reach):
    hidden = hidden_returns(depth, reach=reach)
    assert not (hidden & ~np.isfinite(depth)).any()
    # A plane (one depth) hides nothing.
    assert not hidden_returns(np.where(np.isfinite(depth), 7.0, np.nan), reach=reach).any()


def test_hidden_returns_refuses_bad_options():
    with pytest.raises(ValueError, match="reach"):
        hidden_returns(np.ones((3, 3)), reach=0)
    with pytest.raises(ValueError, match="tolerance"):
        hidden_returns(np.ones((3, 3)), tolerance=1.5)


# ---- Ku et al.'s baseline

def test_morphological_fills_every_pixel_within_the_returns_range_and_keeps_the_nearer_surface():
    sparse, truth = _sparse_planes()
    known = np.isfinite(sparse)
    indices = np.flatnonzero(known)
    dense = morphological_fill(sparse.shape, indices, sparse.ravel()[indices])
    assert np.all(np.isfinite(dense))
    assert dense.min() >= sparse[known].min() and dense.max() <= sparse[known].max()
    # Inside the box the dilation of the inverted depth keeps the box, not the floor behind it.
    assert np.median(np.abs(dense[13:22, 23:32] - 4.0)) < 0.05
    # Above the topmost return each column holds its topmost value (the extension to the top).
    unblurred = morphological_fill(sparse.shape, indices, sparse.ravel()[indices], blur="none")
    assert np.all(np.isfinite(unblurred))


def test_morphological_through_complete_depth_and_its_options():
    sparse, truth = _sparse_planes()
    dense, info = complete_depth(sparse, reconstructor="morphological", blur="none", extrapolate=False)
    assert dense.shape == sparse.shape and info.options["blur"] == "none"
    scored = np.isfinite(truth)
    assert devkit_score(dense, truth)["mae_mm"] < devkit_score(np.where(scored, 10.0, np.nan), truth)["mae_mm"]
    with pytest.raises(ValueError, match="blur"):
        complete_depth(sparse, reconstructor="morphological", blur="bilateral")


def test_near_far_takes_the_nearer_at_an_edge_beside_a_covered_return_and_the_mean_elsewhere():
    near = np.full((1, 9), 10.0)
    far = np.array([[10.5, 12.0, 12.0, 12.0, 12.0, 12.0, 12.0, 12.0, 30.0]])   # an edge from column 1 on
    # One return at column 4, covered by the nearer fill (12 is nearer the farther fill): the
    # nearer wins at the edge within 3 columns of it, the mean elsewhere (column 0: no edge).
    blended = blend_surfaces(near, far, np.array([4]), np.array([12.0]))
    np.testing.assert_allclose(blended, [[10.25, 10, 10, 10, 10, 10, 10, 10, 20]])
    uncovered = blend_surfaces(near, far, np.array([4]), np.array([10.5]))
    np.testing.assert_allclose(uncovered, 0.5 * (near + far))
    sparse, truth = _sparse_planes()
    known = np.isfinite(sparse)
    indices = np.flatnonzero(known)
    values = sparse.ravel()[indices]
    blended = morphological_fill(sparse.shape, indices, values, blur="none", surfaces="near-far")
    assert np.median(np.abs(blended[15:20, 25:30] - 4.0)) < 0.05         # inside the box, the box
    near_fill = _fill_surface(sparse.shape, indices, values, extrapolate=True, median=False, nearer=True)
    far_fill = _fill_surface(sparse.shape, indices, values, extrapolate=True, median=False, nearer=False)
    # The farther-wins fill keeps the floor where the box's edge meets it; the blend is one of the rule's two.
    assert np.any(far_fill[10:25, 20:35] > 5.0) and np.all(near_fill[13:22, 23:32] < 4.01)
    took_near = np.isclose(blended, np.clip(near_fill, values.min(), values.max()), atol=1e-5)
    took_mean = np.isclose(blended, np.clip(0.5 * (near_fill + far_fill), values.min(), values.max()), atol=1e-5)
    assert np.all(took_near | took_mean) and took_near.any() and (took_mean & ~took_near).any()
    dense, info = complete_depth(sparse, reconstructor="morphological", blur="gaussian", surfaces="near-far")
    assert info.options["surfaces"] == "near-far" and np.all(np.isfinite(dense))
    with pytest.raises(ValueError, match="surfaces"):
        complete_depth(sparse, reconstructor="morphological", surfaces="farthest")


def test_complete_depth_refuses_an_empty_map():
    with pytest.raises(ValueError, match="no return"):
        complete_depth(np.full((4, 4), np.nan), reconstructor="nearest")


# ---- the command

def test_complete_command_writes_the_format_and_scores_as_the_devkit(tmp_path):
    sparse, truth = _sparse_planes()
    write_depth_png(tmp_path / "sparse.png", sparse)
    write_depth_png(tmp_path / "gt.png", truth)
    result = CliRunner().invoke(main, ["complete", str(tmp_path / "sparse.png"), "-o", str(tmp_path / "out.png"),
                                       "--reconstructor", "morphological", "--truth", str(tmp_path / "gt.png"),
                                       "--json"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["reconstruct_s"] > 0 and record["reconstructor"] == "morphological"
    written = read_depth_png_m(tmp_path / "out.png")
    expected = devkit_score(written, read_depth_png_m(tmp_path / "gt.png"))
    assert record["metrics"]["rmse_mm"] == pytest.approx(expected["rmse_mm"])
    assert record["metrics_unfilled"]["pixels_scored"] == expected["unfilled"]["pixels_scored"]


def test_complete_command_refuses_a_colour_png_as_depth_and_a_bad_output(tmp_path):
    import imageio.v3 as iio

    iio.imwrite(tmp_path / "rgb.png", np.zeros((4, 4, 3), dtype=np.uint8))
    result = CliRunner().invoke(main, ["complete", str(tmp_path / "rgb.png"), "-o", str(tmp_path / "out.png")])
    assert result.exit_code != 0 and "16-bit grayscale" in result.output and "Traceback" not in result.output
    write_depth_png(tmp_path / "s.png", _sparse_planes()[0])
    result = CliRunner().invoke(main, ["complete", str(tmp_path / "s.png"), "-o", str(tmp_path / "out.npy")])
    assert result.exit_code != 0 and ".png" in result.output


# ---- the semi-dense ground truth of the shared drive

@pytest.fixture(scope="module")
def drive(data_dir):
    from sparsescan.data.kitti_raw import KittiRawDrive

    path = data_dir / DRIVE
    if not path.is_dir():
        pytest.skip("the KITTI raw drive is not in the test data")
    return KittiRawDrive(path)


def test_semi_dense_truth_of_the_shared_drive(drive):
    from sparsescan.data.semi_dense_truth import KITTI_CROP_SHAPE, kitti_crop, semi_dense_frame

    frame = semi_dense_frame(drive, 10, radius=2)
    assert frame.sweeps == (8, 9, 10, 11, 12)
    sparse, truth = kitti_crop(frame.sparse_m), kitti_crop(frame.truth_m)
    assert sparse.shape == truth.shape == KITTI_CROP_SHAPE
    # The frame's own sweep fills about 4 % of the benchmark's crop; five sweeps several times that.
    assert 0.03 < np.isfinite(sparse).mean() < 0.06
    assert np.isfinite(truth).mean() > 2.5 * np.isfinite(sparse).mean()
    assert frame.removed_occluded > 0 and frame.removed_unsupported > 0
    # Where both have a value they mostly agree (the sweep is one of those accumulated).
    both = np.isfinite(sparse) & np.isfinite(truth)
    assert np.median(np.abs(sparse[both] - truth[both])) < 0.05
    with pytest.raises(ValueError, match="radius"):
        semi_dense_frame(drive, 10, radius=-1)


# ---- l1-tv2 whatever the depth's scale

def test_l1_tv2_converges_alike_at_80_m_and_256_m_scales():
    from sparsescan.acquisition import Acquisition
    from sparsescan.reconstruct import reconstruct

    sparse, truth = _sparse_planes(shape=(48, 96), density=0.05, seed=3)
    known = np.isfinite(sparse)
    indices = np.flatnonzero(known)
    results = {}
    for scale in (80.0, 256.0):
        acquisition = Acquisition(shape=sparse.shape, indices=indices, values=sparse.ravel()[indices] / scale,
                                  stages=(), sampler="scan", ratio_target=float(known.mean()))
        depth, info = reconstruct(acquisition, method="l1-tv2")
        assert info.converged and info.iterations < 2000
        assert np.array_equal(depth.ravel()[indices], acquisition.values)   # the samples exactly
        results[scale] = (depth * scale, info.iterations)
    assert results[80.0][1] == results[256.0][1]
    assert np.max(np.abs(results[80.0][0] - results[256.0][0])) < 1e-3 * np.nanmax(sparse)


# ---- what real scans need: visibility, the stated extrapolation above the top, clipping

def _occluded_scan():
    """A wall at 30 m behind a 5 m occluder, scanned on every third row (beams); three returns of
    the wall land inside the occluder (parallax), sandwiched between its returns."""
    truth = np.full((30, 40), 30.0)
    truth[8:22, 10:30] = 5.0
    sparse = np.full(truth.shape, np.nan)
    sparse[2::3] = truth[2::3]
    for row, col in ((11, 15), (14, 20), (17, 25)):
        sparse[row, col] = 30.0
    return sparse, truth


def test_visibility_drops_the_returns_seen_through_an_occluder():
    sparse, truth = _occluded_scan()
    inside = np.zeros(truth.shape, dtype=bool)
    inside[10:19, 12:28] = True          # the occluder away from its edges (where interpolation blurs)
    errors = {}
    for visibility in (True, False):
        dense, _ = complete_depth(sparse, reconstructor="linear", visibility=visibility)
        errors[visibility] = np.abs(dense - truth)[inside].max()
    assert errors[True] < 0.5 < 20 < errors[False]


def test_above_the_topmost_return_the_column_is_extended_and_the_output_is_clipped():
    sparse, truth = _sparse_planes(shape=(40, 60), density=0.2, seed=1)
    sparse[:12] = np.nan                                   # nothing measured in the top rows
    known = np.isfinite(sparse)
    for method in ("linear", "biharmonic", "l1-tv2"):
        dense, _ = complete_depth(sparse, reconstructor=method)
        assert dense.min() >= sparse[known].min() and dense.max() <= sparse[known].max()
        # The extension starts at the highest return within TOP_REACH columns.
        top = ndimage.minimum_filter1d(np.argmax(known, axis=0), size=2 * TOP_REACH + 1, mode="nearest")
        for col in range(0, 60, 7):
            assert top[col] >= 12 and np.all(dense[:top[col], col] == dense[top[col], col])
        left, _ = complete_depth(sparse, reconstructor=method, above_top="method")
        assert np.array_equal(left[12:][known[12:]], dense[12:][known[12:]])
    with pytest.raises(ValueError, match="above_top"):
        complete_depth(sparse, reconstructor="linear", above_top="mirror")


# ---- the intrinsics of the selection sets

def test_intrinsics_give_the_way_back_to_points(tmp_path):
    from sparsescan.completion import sparse_depth_scene
    from sparsescan.data.errors import CorruptFileError
    from sparsescan.data.kitti_depth_png import intrinsics_geometry, read_intrinsics

    (tmp_path / "k.txt").write_text("721.5377 0.0 609.5593 0.0 721.5377 149.854 0.0 0.0 1.0\n")
    matrix = read_intrinsics(tmp_path / "k.txt")
    assert matrix[0, 2] == 609.5593 and matrix[2].tolist() == [0, 0, 1]
    sparse = np.full((352, 1216), np.nan)
    sparse[149, 609] = 10.0
    sparse[149, 681] = 20.0
    scene = sparse_depth_scene(sparse, geometry=intrinsics_geometry(matrix, sparse.shape))
    points = scene.geometry.points(np.nan_to_num(sparse), np.isfinite(sparse))
    # x = (u - cx) z / fx, y = (v - cy) z / fy, in the camera's frame.
    for point, (col, depth) in zip(points, ((609, 10.0), (681, 20.0))):
        np.testing.assert_allclose(point, [(col - 609.5593) * depth / 721.5377, (149 - 149.854) * depth / 721.5377,
                                           depth], rtol=1e-9, atol=1e-9)
    for text in ("1 2 3", "721 0 609 0 721 149 0 1 1", "a b c d e f g h i", "-1 0 0 0 1 0 0 0 1"):
        (tmp_path / "bad.txt").write_text(text)
        with pytest.raises(CorruptFileError, match="intrinsics"):
            read_intrinsics(tmp_path / "bad.txt")


def test_the_diamond_dilation_is_scipys_with_the_diamond_footprint():
    from scipy import ndimage

    from sparsescan.reconstruct.morphological import _dilate_diamond_5

    image = np.random.default_rng(5).random((23, 31)) * (np.random.default_rng(6).random((23, 31)) < 0.2)
    footprint = np.add.outer(np.abs(np.arange(-2, 3)), np.abs(np.arange(-2, 3))) <= 2
    assert np.array_equal(_dilate_diamond_5(image), ndimage.grey_dilation(image, footprint=footprint, mode="nearest"))


@settings(max_examples=30, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(2, 12)),
                  elements=st.one_of(st.just(np.nan), st.floats(-5.0, 5.0))))
def test_morphological_is_finite_within_the_samples_range_on_any_samples(image):
    known = np.isfinite(image)
    if not known.any():
        return
    indices = np.flatnonzero(known)
    for blur in ("median-gaussian", "gaussian", "none"):
        for surfaces in ("near", "near-far"):
            dense = morphological_fill(image.shape, indices, image.ravel()[indices], blur=blur, surfaces=surfaces)
            assert np.all(np.isfinite(dense))
            assert dense.min() >= image[known].min() and dense.max() <= image[known].max()


def test_columns_without_a_return_within_reach_keep_the_methods_values():
    sparse, _ = _sparse_planes(shape=(40, 80), density=0.2, seed=2)
    sparse[:, :40] = np.nan
    sparse[:10] = np.nan
    extended, _ = complete_depth(sparse, reconstructor="nearest")
    own, _ = complete_depth(sparse, reconstructor="nearest", above_top="method")
    far = slice(0, 40 - TOP_REACH - 1)
    assert np.array_equal(extended[:, far], own[:, far])
    assert np.isfinite(sparse[10, 45:76]).any()          # so column 60's extension starts at row 10
    assert np.all(extended[:10, 60] == extended[10, 60])


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.float64, st.tuples(st.integers(1, 14), st.integers(1, 40)),
                  elements=st.one_of(st.just(np.nan), st.just(np.nan), st.floats(0.5, 80.0))),
       st.booleans(), st.booleans(), st.integers(1, 40))
def test_the_kernel_fills_small_and_holed_images_as_numpy_does(image, blur, extrapolate, first_blank_column):
    # Widths from 1 (the Gaussian's mirrored ends), columns with no return at all (the fill left
    # for the end: the nearest column's), holes the 7 x 7 and 31 x 31 fills do not reach.
    from sparsescan.reconstruct import morphological as module

    if module._native_fill is None:
        pytest.skip("the native kernel is not built with morphological_fill")
    image = image.copy()
    image[:, first_blank_column:] = np.nan
    known = np.isfinite(image)
    if not known.any():
        return
    indices = np.flatnonzero(known)
    values = image.ravel()[indices]
    reference = module.morphological_fill(image.shape, indices, values, blur="gaussian" if blur else "none",
                                          extrapolate=extrapolate)
    native = module._native_fill(indices, values, image.shape, extrapolate=extrapolate, blur=blur)
    np.testing.assert_allclose(native, reference, rtol=1e-6, atol=1e-5)


def test_the_kernel_and_numpy_run_the_same_morphological_pipeline():
    from sparsescan.reconstruct import morphological as module

    if module._native_fill is None:
        pytest.skip("the native kernel is not built with morphological_fill")
    sparse, _ = _sparse_planes(shape=(60, 90), density=0.05, seed=4)
    sparse[:15] = np.nan
    sparse[50:, :20] = np.nan                                # a hole the 31 x 31 fill cannot reach
    known = np.isfinite(sparse)
    indices = np.flatnonzero(known)
    for blur in ("gaussian", "none"):
        for extrapolate in (True, False):
            reference = module.morphological_fill(sparse.shape, indices, sparse.ravel()[indices], blur=blur,
                                                  extrapolate=extrapolate)
            native = module._native_fill(indices, sparse.ravel()[indices], sparse.shape, extrapolate=extrapolate,
                                         blur=blur == "gaussian")
            np.testing.assert_allclose(native, reference, rtol=1e-6, atol=1e-5)
            # (jittered: the lattice floor puts fills exactly a tenth apart, where float32 rounding flips the rule)
            jittered = sparse.ravel()[indices] * (1.0 + 1e-3 * np.random.default_rng(7).random(indices.size))
            reference = module.morphological_fill(sparse.shape, indices, jittered, blur=blur,
                                                  extrapolate=extrapolate, surfaces="near-far")
            native = module._native_fill(indices, jittered, sparse.shape, extrapolate=extrapolate,
                                         blur=blur == "gaussian", near_far=True)
            np.testing.assert_allclose(native, reference, rtol=1e-6, atol=1e-5)
    dense, info = complete_depth(sparse, reconstructor="morphological", blur="gaussian")
    assert info.options["engine"] == "native"
    assert complete_depth(sparse, reconstructor="morphological")[1].options["engine"] == "numpy"   # the median
    with pytest.raises(ValueError, match="engine='native'"):
        complete_depth(sparse, reconstructor="morphological", engine="native")


def test_camera_plane_scans_take_the_camera_plane_defaults_under_the_callers_options():
    sparse = np.full((6, 8), np.nan)
    sparse[::2, ::3] = 10.0
    scan = prepare_scan(sparse_depth_scene(sparse), visibility=False)
    assert scan.options_for("l1-tv2", {}) == CAMERA_PLANE_DEFAULTS["l1-tv2"]
    assert scan.options_for("l1-tv2-diag", {}) == CAMERA_PLANE_DEFAULTS["l1-tv2-diag"] == {"tol": 2e-4}
    assert scan.options_for("l1-tv2", {"tol": 1e-5, "max_iterations": 9}) == {"tol": 1e-5, "max_iterations": 9}
    assert scan.options_for("biharmonic", {}) == {}
    # A range image is no camera plane: the reconstructor's own defaults.
    range_scan = dataclasses.replace(scan, scene=dataclasses.replace(scan.scene, metadata={}))
    assert range_scan.options_for("l1-tv2", {}) == {}
