"""The KITTI frame as scenes: range image (rows = beams) and camera plane, checked on the shared
frame against hand computations, and on synthetic scans by property tests; every sampler and the
simulated LiDAR on both; held-out completion; points out."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sparsescan
from sparsescan.completion import complete_heldout, split_heldout
from sparsescan.data import (DataError, PointCloud, bin_range_image, camera_scene, load_scene, lookup_scene,
                             range_image_scene, read_kitti_bin, read_kitti_calibration, read_ply,
                             recover_beams, write_scene_points)
from sparsescan.data.camera import project_to_camera
from sparsescan.data.range_image import measured_azimuth_step_deg
from sparsescan.data.synthetic_scan import synthetic_scan
from sparsescan.metrics import field_metrics
from sparsescan.reconstruct import reconstruct
from sparsescan.sensor import SimulatedLidar

FRAME = "kitti/object/training"


@pytest.fixture(scope="session")
def kitti_dir(data_dir):
    root = data_dir / FRAME
    if not (root / "velodyne/000000.bin").is_file():
        pytest.skip("the KITTI frame is not in the test data")
    return root


@pytest.fixture(scope="session")
def scan(kitti_dir):
    return read_kitti_bin(kitti_dir / "velodyne/000000.bin")


@pytest.fixture(scope="session")
def range_scene(data_dir, kitti_dir):
    return load_scene("kitti/000000/range", data_dir=data_dir)


@pytest.fixture(scope="session")
def camera(data_dir, kitti_dir):
    return load_scene("kitti/000000/camera", data_dir=data_dir)


# ------------------------------------------------------------------------------- shared frame


def test_the_shared_scan_is_read_whole(scan):
    assert len(scan) == 115_384 and np.isfinite(scan.xyz).all()


def test_beams_come_from_the_azimuth_wraps_of_the_shared_scan(scan):
    beams = recover_beams(scan.xyz)
    # 64 lasers; the file starts half way round the first laser's sweep and ends half way round
    # the last, so 65 sweeps: 63 whole and two halves.
    assert beams.max() + 1 == 65
    sizes = np.bincount(beams)
    assert sizes[0] < 1100 and sizes[-1] < 600 and sizes[1:-1].min() > 1100
    az = np.degrees(np.arctan2(scan.xyz[:, 1], scan.xyz[:, 0]))
    for beam in range(65):  # within a sweep the azimuth only climbs (up to sub-step jitter)
        assert np.diff(az[beams == beam]).min() > -1.0


def test_registered_range_image_at_the_default_layout(range_scene, scan):
    assert range_scene.shape == lookup_scene("kitti/000000/range").shape == (65, 502)
    assert range_scene.unit == "m" and range_scene.unit_scale == 120.0
    assert range_scene.metadata["fov_deg"] == (-45.0, 45.0)
    assert range_scene.metadata["fill_share"] == pytest.approx(0.894, abs=0.001)
    step = measured_azimuth_step_deg(scan.xyz, recover_beams(scan.xyz))
    assert step == pytest.approx(0.1794, abs=1e-3) and range_scene.geometry.azimuth_step_deg == pytest.approx(90 / 502)


def test_range_image_keeps_the_nearest_return_of_each_cell_and_its_rows_are_beams(scan):
    image = bin_range_image(scan)
    known = image.source_index >= 0
    beams = recover_beams(scan.xyz)
    rows = np.nonzero(known)[0]
    kept_beams = beams[image.source_index[known]]
    for row in range(image.range_m.shape[0]):
        assert len(set(kept_beams[rows == row])) <= 1
    # brute force on every cell: no point of its beam binned into it is nearer
    ranges = np.linalg.norm(scan.xyz, axis=1)
    az = np.degrees(np.arctan2(scan.xyz[:, 1], scan.xyz[:, 0]))
    col = np.floor((45.0 - az) / image.geometry.azimuth_step_deg)
    col[az == -45.0] = image.range_m.shape[1] - 1  # the field of view is closed at both ends
    row_of_beam = np.argsort(image.beam_of_row)
    inside = (col >= 0) & (col < image.range_m.shape[1])
    best = np.full(image.range_m.shape, np.inf)
    np.minimum.at(best, (row_of_beam[beams[inside]], col[inside].astype(int)), ranges[inside])
    np.testing.assert_array_equal(np.where(known, image.range_m, np.inf), best)


def test_round_trip_points_range_image_points_within_the_binning_error(scan):
    image = bin_range_image(scan, fov_deg=(-180, 180))
    known = image.source_index >= 0
    back = image.geometry.points(image.range_m, known)
    source = scan.xyz[image.source_index[known]]
    r = np.linalg.norm(source, axis=1)
    bound = r * np.cos(image.geometry.elevation_rad[known]) * np.radians(image.geometry.azimuth_step_deg) / 2
    error = np.linalg.norm(back - source, axis=1)
    assert (error <= bound + 1e-9).all()
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), r)


def _project_by_hand(point, calib):
    """y = P2 * R0_rect * Tr_velo_to_cam * X, written out with explicit sums."""
    p2, r0, tr = calib.matrix("P2"), calib.matrix("R0_rect"), calib.matrix("Tr_velo_to_cam")
    cam = [sum(tr[i][j] * point[j] for j in range(3)) + tr[i][3] for i in range(3)]
    rect = [sum(r0[i][j] * cam[j] for j in range(3)) for i in range(3)] + [1.0]
    y = [sum(p2[i][j] * rect[j] for j in range(4)) for i in range(3)]
    return y[0] / y[2], y[1] / y[2], y[2]


def test_projection_matches_points_projected_by_hand(scan, camera, kitti_dir):
    calib = read_kitti_calibration(kitti_dir / "calib/000000.txt")
    projection = project_to_camera(scan, calib, image_shape=camera.shape)
    rows, cols = np.nonzero(projection.source_index >= 0)
    pick = np.random.default_rng(0).choice(rows.size, 40, replace=False)
    for row, col in zip(rows[pick], cols[pick]):
        u, v, w = _project_by_hand(scan.xyz[projection.source_index[row, col]].tolist(), calib)
        assert (int(np.floor(u + 0.5)), int(np.floor(v + 0.5))) == (col, row)
        assert camera.depth[row, col] * camera.unit_scale == pytest.approx(w, rel=1e-12)
    # z-buffer: every point projecting into a pixel is at least as far as the one it kept
    u, v, w = projection.geometry.project(scan.xyz)
    inside = (w > 0) & (np.floor(u + 0.5) >= 0) & (np.floor(u + 0.5) < camera.shape[1]) & \
             (np.floor(v + 0.5) >= 0) & (np.floor(v + 0.5) < camera.shape[0])
    kept = projection.depth_m[np.floor(v[inside] + 0.5).astype(int), np.floor(u[inside] + 0.5).astype(int)]
    assert (w[inside] >= kept).all()


def test_camera_plane_is_semi_dense_with_the_colour_view(camera):
    assert camera.shape == (370, 1224) and camera.color.shape == (370, 1224, 3)
    assert 0.03 < camera.valid.mean() < 0.06  # "a few per cent of the image's pixels"
    assert camera.unit == "m" and camera.geometry.kind == "camera"


def test_camera_round_trip_through_the_intrinsics_gives_the_kept_points_back(scan, camera, kitti_dir):
    calib = read_kitti_calibration(kitti_dir / "calib/000000.txt")
    projection = project_to_camera(scan, calib, image_shape=camera.shape)
    known = projection.source_index >= 0
    rows, cols = np.nonzero(known)
    u, v, _ = projection.geometry.project(scan.xyz[projection.source_index[known]])
    back = camera.geometry.points(projection.depth_m, known)
    # exact up to rounding the sub-pixel position to the pixel centre
    reprojected_u, reprojected_v, w = camera.geometry.project(back)
    np.testing.assert_allclose(reprojected_u, cols, atol=1e-6)
    np.testing.assert_allclose(reprojected_v, rows, atol=1e-6)
    assert (np.abs(u - cols) <= 0.5 + 1e-9).all() and (np.abs(v - rows) <= 0.5 + 1e-9).all()
    np.testing.assert_allclose(w, projection.depth_m[known])


def test_crop_keeps_the_way_back(data_dir, kitti_dir, camera, range_scene):
    crop = (150, 300, 64, 200)
    cropped = load_scene("kitti/000000/camera", data_dir=data_dir, crop=crop)
    mask = cropped.valid
    np.testing.assert_allclose(
        cropped.geometry.points(cropped.to_original(np.nan_to_num(cropped.depth)), mask),
        camera.geometry.points(camera.to_original(np.nan_to_num(camera.depth)),
                               np.pad(mask, ((150, 370 - 214), (300, 1224 - 500)))))
    window = load_scene("kitti/000000/range", data_dir=data_dir, crop=(0, 100, 65, 50))
    np.testing.assert_allclose(window.geometry.column_azimuth_deg(), range_scene.geometry.column_azimuth_deg()[100:150])


def test_query_options_and_point_cloud_paths(data_dir, kitti_dir):
    wide = load_scene("kitti/000000/range?fov=-180,180&columns=1000&max_range=80", data_dir=data_dir)
    assert wide.shape == (65, 1000) and wide.unit_scale == 80.0 and wide.metadata["dropped_beyond_max_range"] == 0
    assert load_scene(str(kitti_dir / "velodyne/000000.bin")).shape == (65, 502)
    with pytest.raises(ValueError, match="fov must be MIN,MAX"):
        load_scene("kitti/000000/range?fov=wide", data_dir=data_dir)
    with pytest.raises(ValueError, match="columns is not an option of scene family 'kitti'; it takes max_depth"):
        load_scene("kitti/000000/camera?columns=3", data_dir=data_dir)
    with pytest.raises(DataError, match=r"kitti/000001/range is not in the data directory .*frames there: 000000"):
        load_scene("kitti/000001/range", data_dir=data_dir)
    with pytest.raises(ValueError, match="FRAME six digits"):
        load_scene("kitti/1/range", data_dir=data_dir)


def test_any_frame_present_in_the_data_directory_loads_by_its_number(data_dir, kitti_dir, tmp_path):
    # A second frame made from the shared one: its files under the number 000001.
    root = tmp_path / "kitti" / "object" / "training"
    for folder, suffix in (("velodyne", ".bin"), ("calib", ".txt"), ("image_2", ".png")):
        (root / folder).mkdir(parents=True)
        (root / folder / f"000001{suffix}").symlink_to(kitti_dir / folder / f"000000{suffix}")
    camera = load_scene("kitti/000001/camera", data_dir=tmp_path)
    shared = load_scene("kitti/000000/camera", data_dir=data_dir)
    assert camera.name == "kitti/000001/camera" and camera.shape == shared.shape
    np.testing.assert_array_equal(camera.depth, shared.depth)
    assert load_scene("kitti/000001/range?columns=300", data_dir=tmp_path).shape == (65, 300)
    with pytest.raises(DataError, match="frames there: 000001"):
        load_scene("kitti/000000/range", data_dir=tmp_path)


def test_missing_frame_says_it_is_not_downloaded(tmp_path):
    with pytest.raises(DataError, match="KITTI frames are not downloaded"):
        load_scene("kitti/000000/camera", data_dir=tmp_path)


# ---------------------------------------------------------------------- samplers on both kinds


@pytest.fixture(scope="session")
def both_kinds(data_dir, kitti_dir):
    """Small windows of each kind (the two-stage samplers reconstruct with ADMM)."""
    return {"range": load_scene("kitti/000000/range", data_dir=data_dir, crop=(0, 150, 65, 128)),
            "camera": load_scene("kitti/000000/camera", data_dir=data_dir, crop=(170, 400, 96, 128))}


@pytest.mark.parametrize("sampler", list(sparsescan.SAMPLERS))
@pytest.mark.parametrize("kind", ["range", "camera"])
def test_every_sampler_and_the_simulated_lidar_work_on_both_scene_kinds(both_kinds, sampler, kind):
    scene = both_kinds[kind]
    budget = {"pilot_ratio": 0.1, "extra_ratio": 0.1} if sampler == "knn-additive" else {"ratio": 0.2}
    if sampler == "twostage-rgb" and scene.color is None:
        with pytest.raises(ValueError, match="no colour view"):
            sparsescan.sample(scene, sampler, rng=1, **budget)
        return
    if sampler == "knn-streaming" and kind == "camera":
        # Most of this window returns nothing, and a return with no known neighbour has no
        # gradient (docs/kernel.md §2): the running tau sees too little to spend the budget, and
        # says so. (Counted as depth 0, every no-return's edge used to look like an edge.)
        with pytest.warns(RuntimeWarning, match="of the budget"):
            acq = sparsescan.sample(scene, sampler, rng=1, **budget)
        assert acq.shape == scene.shape and 0.1 <= acq.ratio_achieved < 0.25
    else:
        acq = sparsescan.sample(scene, sampler, rng=1, **budget)
        assert acq.shape == scene.shape and 0.15 < acq.ratio_achieved < 0.25
    flat = scene.depth.ravel()
    np.testing.assert_array_equal(np.isnan(acq.values), np.isnan(flat[acq.indices]))
    np.testing.assert_array_equal(acq.values[acq.returned], flat[acq.indices[acq.returned]])
    depth, _ = reconstruct(acq, method="nearest")
    assert np.isfinite(depth).all()


# ------------------------------------------------------------------------- held-out completion


def test_heldout_split_is_seeded_disjoint_and_unseen(camera):
    visible, heldout = split_heldout(camera, heldout_share=0.2, rng=7)
    assert heldout.sum() == int(np.floor(0.2 * camera.valid.sum() + 0.5))
    assert not (visible.valid & heldout).any() and ((visible.valid | heldout) == camera.valid).all()
    np.testing.assert_array_equal(split_heldout(camera, heldout_share=0.2, rng=7)[1], heldout)
    lidar = SimulatedLidar(visible)
    assert np.isnan(lidar.measure(np.flatnonzero(heldout.ravel())[:50])).all()  # the sensor never reports them
    with pytest.raises(ValueError, match="heldout_share"):
        split_heldout(camera, heldout_share=1.0)


def test_heldout_returns_are_the_scans_returns_under_either_unknown_policy(camera):
    zero = camera.with_unknown_policy("zero")
    assert zero.valid.all()
    _, heldout = split_heldout(zero, heldout_share=0.2, rng=7)
    np.testing.assert_array_equal(heldout, split_heldout(camera, heldout_share=0.2, rng=7)[1])


def test_completion_scores_only_the_heldout_returns(camera):
    record = complete_heldout(camera, reconstructor="nearest", heldout_share=0.2, rng=0)
    heldout = record["heldout"]
    assert record["input_returns"] + record["hidden_returns"] + record["heldout_returns"] == camera.valid.sum()
    truth_m = camera.to_original(np.nan_to_num(camera.depth))
    by_hand = field_metrics(camera.to_original(record["depth"]), truth_m, mask=heldout)
    assert record["rmse_mm"] == pytest.approx(by_hand["rmse_mm"]) and record["pixels_scored"] == heldout.sum()
    # nearest copies an input return: on held-out pixels it is never the held-out value itself
    # unless a neighbour had the same depth, so the error is real
    assert record["mae_mm"] > 0 and 0.5 < record["delta1"] <= 1.0


# ------------------------------------------------------------------------------- points out


def test_points_out_through_the_beam_layout_mark_the_measured_ones(range_scene, scan, tmp_path):
    acq = sparsescan.sample(range_scene, "grid", ratio=0.2)
    depth, _ = reconstruct(acq, method="nearest")
    measured = acq.mask & np.isfinite(acq.sparse_image())
    count = write_scene_points(tmp_path / "out.ply", range_scene, depth, measured=measured).points
    cloud = read_ply(tmp_path / "out.ply")
    assert count == len(cloud) == np.count_nonzero(depth > 0)
    from plyfile import PlyData

    vertex = PlyData.read(str(tmp_path / "out.ply"))["vertex"].data
    marked = vertex["measured"].astype(bool)
    assert marked.sum() == measured.sum()
    np.testing.assert_array_equal(measured[vertex["row"][marked], vertex["col"][marked]], True)
    # a measured cell comes back as its own return, within the binning error
    image = bin_range_image(scan)
    src = scan.xyz[image.source_index[vertex["row"][marked], vertex["col"][marked]]]
    err = np.linalg.norm(cloud.xyz[marked] - src, axis=1)
    assert err.max() <= np.linalg.norm(src, axis=1).max() * np.radians(range_scene.geometry.azimuth_step_deg) / 2 + 1e-4


def test_points_out_through_the_intrinsics(camera, tmp_path):
    count = write_scene_points(tmp_path / "cam.ply", camera, np.nan_to_num(camera.depth)).points
    assert count == camera.valid.sum()
    back = read_ply(tmp_path / "cam.ply")
    u, v, w = camera.geometry.project(back.xyz)
    assert np.all(w > 0) and np.abs(u - np.round(u)).max() < 1e-3
    with pytest.raises(ValueError, match="no geometry"):
        write_scene_points(tmp_path / "x.ply", sparsescan.load_scene("synthetic/planes?shape=8x8"), np.ones((8, 8)))


# ------------------------------------------------------------------ synthetic scans (properties)


def _order_separates_beams(scan) -> bool:
    """Whether the points' order alone can tell every beam from the next: a new beam shows where
    the azimuth falls back, so each must return in the first and the last quarter of its turn."""
    azimuth = np.degrees(np.arctan2(scan.cloud.xyz[:, 1], scan.cloud.xyz[:, 0]))
    return all(azimuth[scan.beam == b].min() < -90 and azimuth[scan.beam == b].max() > 90
               for b in np.unique(scan.beam))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), beams=st.integers(2, 32), steps=st.integers(90, 900))
def test_beams_recovered_from_the_order_are_the_true_beams(seed, beams, steps):
    scan = synthetic_scan(seed=seed, beams=beams, steps=steps)
    recovered = recover_beams(scan.cloud.xyz)
    # A new beam shows in the order where the azimuth falls back: a beam whose few returns all lie
    # near the start of the turn (an upward laser that hits little; seed 70, 4 beams, 90 steps:
    # 3 returns) cannot be told from the next one by the order alone. Where every beam returns in
    # the first and the last quarter of its turn, the recovered beams are the true ones exactly;
    # otherwise a recovered beam still never splits a true one.
    separable = _order_separates_beams(scan)
    if separable:
        np.testing.assert_array_equal(recovered, scan.beam)
    else:
        new_recovered, new_true = np.diff(recovered) != 0, np.diff(scan.beam) != 0
        assert not (new_recovered & ~new_true).any()


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), beams=st.integers(2, 32), columns=st.integers(30, 1200),
       fov=st.sampled_from([(-180.0, 180.0), (-45.0, 45.0), (10.0, 170.0)]))
def test_synthetic_round_trip_within_the_binning_error_and_rows_are_beams(seed, beams, columns, fov):
    scan = synthetic_scan(seed=seed, beams=beams, steps=720)
    image = bin_range_image(scan.cloud, fov_deg=fov, columns=columns)
    known = image.source_index >= 0
    source = scan.cloud.xyz[image.source_index[known]]
    back = image.geometry.points(image.range_m, known)
    r = np.linalg.norm(source, axis=1)
    bound = r * np.cos(image.geometry.elevation_rad[known]) * np.radians(image.geometry.azimuth_step_deg) / 2
    assert (np.linalg.norm(back - source, axis=1) <= bound + 1e-9).all()
    rows = np.nonzero(known)[0]
    true_beam = scan.beam[image.source_index[known]]
    # The rows are the beams recovered from the order (seed 502, 18 beams: beams 0 and 1 return
    # only between 6 and 46 degrees, so they share a row); a true beam is never split over rows.
    if _order_separates_beams(scan):
        assert all(np.unique(true_beam[rows == row]).size == 1 for row in np.unique(rows))
    assert all(np.unique(rows[true_beam == beam]).size == 1 for beam in np.unique(true_beam))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_synthetic_scene_is_a_valid_range_scene_with_a_ring_field_too(seed):
    scan = synthetic_scan(seed=seed, beams=8, steps=360)
    from_order = range_image_scene(scan.cloud, fov_deg=(-180, 180), columns=360)
    with_ring = range_image_scene(PointCloud(xyz=scan.cloud.xyz, ring=scan.beam), fov_deg=(-180, 180), columns=360)
    # The order shows a new beam where the azimuth falls back by more than 90 degrees: a beam whose
    # returns all lie near the start of the turn (an upward laser that hits little) cannot be told
    # from the next one by its order alone. Where every beam returns in the first and the last
    # quarter of its turn, the two readings must agree exactly.
    separable = _order_separates_beams(scan)
    if separable:
        np.testing.assert_array_equal(from_order.depth, with_ring.depth)
    else:
        assert from_order.depth.shape[0] <= with_ring.depth.shape[0]
    assert from_order.metadata["beams_from"] == "azimuth wraps" and with_ring.metadata["beams_from"] == "ring field"


def test_a_scan_with_no_point_in_the_field_of_view_is_refused():
    behind = PointCloud(xyz=np.array([[-10.0, 0.1, 0.0], [-10.0, -0.1, 0.5]]))
    with pytest.raises(DataError, match=r"no point of the scan .* lies in the field of view fov_deg=\(-45, 45\)"):
        range_image_scene(behind, columns=10)
    with pytest.raises(DataError, match="within max_range_m=5"):
        range_image_scene(PointCloud(xyz=np.array([[10.0, 0.0, 0.0]])), columns=10, max_range_m=5)
    with pytest.raises(ValueError, match="fov_deg must satisfy"):
        range_image_scene(behind, fov_deg=(45, -45), columns=10)


def test_a_scan_that_misses_the_camera_is_refused():
    from sparsescan.data.calibration import KittiCalibration

    calibration = KittiCalibration(matrices={
        "P2": np.array([[100.0, 0, 50, 0], [0, 100.0, 50, 0], [0, 0, 1, 0]]), "R0_rect": np.eye(3),
        "Tr_velo_to_cam": np.array([[0.0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0]])})
    with pytest.raises(DataError, match="no point of the scan .* projects into camera 2"):
        camera_scene(PointCloud(xyz=np.array([[-5.0, 0.0, 0.0]])), calibration, image_shape=(100, 100))
    scene = camera_scene(PointCloud(xyz=np.array([[5.0, 0.0, 0.0], [9.0, 0.0, 0.0]])), calibration,
                         image_shape=(100, 100))
    assert scene.valid.sum() == 1 and scene.depth[50, 50] * scene.unit_scale == pytest.approx(5.0)
