"""Real sequences as scene sources: the KITTI raw drive, a KITTI odometry sequence (written here
from the drive's scans and poses) and the Ouster recordings, each with one layout for all its
frames, its poses and times; the drive streamed through the library's frame loop."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from sparsescan.data import parse_source
from sparsescan.data.kitti_odometry import KittiOdometrySequence
from sparsescan.data.kitti_raw import KittiRawDrive
from sparsescan.pipeline import stream
from sparsescan.scene import check_pose

OUSTER_128 = "ouster/OS-1-128_v2.3.0_1024x10_lb_n3.pcap"
OUSTER_32 = "ouster/OS-1-32-G_v2.1.1_1024x10.pcap"


@pytest.fixture(scope="module")
def drive_dir(raw_drive_dir):
    return raw_drive_dir


def test_the_drive_is_a_sequence_with_one_layout(drive_dir):
    source = parse_source(str(drive_dir))
    assert source.family == "kitti-raw" and source.frame_count() == 20
    scenes = list(source.frames())
    assert {scene.shape for scene in scenes} == {(65, 502)}
    assert all(scene.geometry is scenes[0].geometry for scene in scenes)
    assert scenes[3].pose is not None and scenes[3].timestamp > scenes[2].timestamp
    narrow = parse_source(f"{drive_dir}?columns=400&frame=2").load()
    assert narrow.shape == (65, 400) and narrow.name.endswith("0000000002")
    with pytest.raises(ValueError, match="columns"):
        parse_source(f"{drive_dir}?columns=0")


def test_the_drive_streams_in_order_with_the_temporal_planner(drive_dir):
    frames = list(parse_source(str(drive_dir)).frames())[:4]
    results = list(stream(frames, "temporal", "biharmonic", sampler_options={"ratio": 0.1}, rng=0))
    assert [r.index for r in results] == [0, 1, 2, 3]
    assert results[0].acquisition.info["fallback"] == "first frame"
    assert all(r.acquisition.info["fallback"] is None for r in results[1:])
    assert all(r.record()["unit"] == "m" and r.record()["samples"] > 0 for r in results)


def _write_odometry(drive_dir, root, frames=3, poses=True):
    drive = KittiRawDrive(drive_dir)
    sequence = root / "sequences" / "04"
    (sequence / "velodyne").mkdir(parents=True)
    for i in range(frames):
        shutil.copy(drive.scan_path(i), sequence / "velodyne" / f"{i:06d}.bin")
    tr = np.eye(4)
    tr[:3] = drive.calibration.matrix("Tr_velo_to_cam")
    p0 = drive.calibration.matrix("P0")
    (sequence / "calib.txt").write_text("".join(f"P{c}: " + " ".join(f"{v:.12e}" for v in p0.ravel()) + "\n"
                                                for c in range(4))
                                        + "Tr: " + " ".join(f"{v:.12e}" for v in tr[:3].ravel()) + "\n")
    (sequence / "times.txt").write_text("".join(f"{t - drive.timestamps[0]:.6e}\n"
                                                for t in drive.timestamps[:frames]))
    if poses:
        (root / "poses").mkdir()
        first_inv = np.linalg.inv(drive.poses[0])
        lines = []
        for i in range(frames):
            camera = tr @ (first_inv @ drive.poses[i]) @ np.linalg.inv(tr)  # camera 0 in the first camera 0
            lines.append(" ".join(f"{v:.15e}" for v in camera[:3].ravel()))
        (root / "poses" / "04.txt").write_text("\n".join(lines) + "\n")
    return drive, sequence


def test_an_odometry_sequence_reads_its_poses_as_the_velodynes(drive_dir, tmp_path):
    drive, folder = _write_odometry(drive_dir, tmp_path)
    sequence = KittiOdometrySequence(folder)
    assert len(sequence) == 3
    relative = [np.linalg.inv(drive.poses[0]) @ drive.poses[i] for i in range(3)]
    np.testing.assert_allclose(sequence.poses, relative, atol=1e-9)
    for pose in sequence.poses:
        check_pose(pose)
    assert sequence.timestamps[0] == 0.0 and np.all(np.diff(sequence.timestamps) > 0.1)
    source = parse_source(str(folder))
    assert source.family == "kitti-odometry" and source.frame_count() == 3
    scenes = list(source.frames())
    assert scenes[1].shape == (65, 502) and scenes[1].geometry is scenes[2].geometry
    np.testing.assert_array_equal(scenes[2].depth, drive.range_scene(2).depth)


def test_an_odometry_sequence_without_poses_falls_back_to_knn(drive_dir, tmp_path):
    _, folder = _write_odometry(drive_dir, tmp_path, frames=2, poses=False)
    assert KittiOdometrySequence(folder).poses is None
    results = list(stream(parse_source(str(folder)).frames(), "temporal", "biharmonic",
                          sampler_options={"ratio": 0.1}, rng=0))
    assert [r.acquisition.info["fallback"] for r in results] == ["first frame", "lost pose"]


def test_a_malformed_odometry_sequence_is_refused(drive_dir, tmp_path):
    _, folder = _write_odometry(drive_dir, tmp_path)
    (tmp_path / "poses" / "04.txt").write_text("1 0 0\n")
    with pytest.raises(ValueError, match="has 1 lines"):
        KittiOdometrySequence(folder).poses
    (folder / "velodyne" / "000001.bin").rename(folder / "velodyne" / "000007.bin")
    with pytest.raises(ValueError, match="without a gap"):
        KittiOdometrySequence(folder)


def test_the_ouster_recordings_are_destaggered_range_images(data_dir):
    pytest.importorskip("ouster.sdk", reason="the Ouster reader needs the optional ouster-sdk")
    path = data_dir / OUSTER_128
    if not path.is_file():
        pytest.skip("the Ouster recordings are not in the test data")
    source = parse_source(str(path))
    assert source.family == "ouster" and source.frame_count() == 3
    scenes = list(source.frames())
    assert {scene.shape for scene in scenes} == {(128, 1024)}
    assert all(0.80 < scene.valid.mean() < 0.84 for scene in scenes)  # the README: about 82 %
    assert all(scene.geometry is scenes[0].geometry for scene in scenes)
    steps = np.diff([scene.timestamp for scene in scenes])
    assert np.all((steps > 0.095) & (steps < 0.105))
    assert np.allclose(scenes[0].pose, np.eye(4)) and scenes[2].pose[0, 3] > scenes[1].pose[0, 3] > 0
    # The rows are the beams at their altitude angles, highest first.
    rows = scenes[0].geometry.elevation_rad[:, 0]
    assert rows[0] > 0.3 > -0.3 > rows[-1] and np.all(np.diff(rows) < 0)
    single = parse_source(str(data_dir / OUSTER_32)).load()
    assert single.shape == (32, 1024) and single.pose is None
