"""The KITTI raw drive reader: the shared drive's frames, times, poses and calibration against
what the files and the vehicle's own velocity say; the devkit's OXTS-to-pose formula by property
tests; malformed drives refused naming the file."""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan.data import CorruptFileError, SceneNotFoundError, camera_scene
from sparsescan.files import FileRefusedError
from sparsescan.data.kitti_raw import EARTH_RADIUS_M, KittiRawDrive, oxts_to_poses
from sparsescan.scene import check_pose

@pytest.fixture(scope="module")
def drive_dir(raw_drive_dir):
    return raw_drive_dir


@pytest.fixture(scope="module")
def drive(drive_dir):
    return KittiRawDrive(drive_dir)


def test_frames_times_and_points(drive):
    assert len(drive) == 20
    assert drive.frame_numbers.tolist() == list(range(20))
    steps = np.diff(drive.timestamps)
    assert drive.timestamps.dtype == np.float64 and steps.shape == (19,)
    assert np.all((steps > 0.1) & (steps < 0.107))  # a 10 Hz spin, 0.1034 s here
    # The first line of timestamps.txt, read by hand: 2011-09-26 13:08:24.957314930 UTC.
    assert drive.timestamps[0] == pytest.approx(1317042504.957314930, abs=1e-6)
    points = drive.points(3)
    assert points.dtype == np.float32 and points.ndim == 2 and points.shape[1] == 4
    assert 111_000 <= len(points) <= 122_000
    assert drive.image_path(0).name == "0000000000.png"


def test_poses_are_rigid_and_follow_the_vehicle(drive):
    poses = drive.poses
    assert poses.shape == (20, 4, 4)
    for pose in poses:
        check_pose(pose)
    # Frame 0's IMU pose is the identity, so its velodyne pose is inv(T_velo_imu).
    imu_to_velo = np.eye(4)
    imu_to_velo[:3] = drive.calibration.matrix("Tr_imu_to_velo")
    np.testing.assert_allclose(poses[0] @ imu_to_velo, np.eye(4), atol=1e-12)
    # Between sweeps the velodyne moves forward (its own x) by about the OXTS forward speed (vf,
    # column 8) times the OXTS time step (the OXTS clock steps 0.10-0.11 s).
    oxts_seconds = np.array([1.0e-9 * np.datetime64(line.replace(" ", "T"), "ns").astype(np.int64)
                             for line in (drive.path / "oxts/timestamps.txt").read_text().splitlines()[:20]])
    for i in range(1, 20):
        relative = np.linalg.inv(poses[i - 1]) @ poses[i]
        travelled = drive.oxts[i - 1:i + 1, 8].mean() * (oxts_seconds[i] - oxts_seconds[i - 1])
        assert relative[0, 3] == pytest.approx(travelled, rel=0.03)
        assert abs(relative[1, 3]) < 0.1 and abs(relative[2, 3]) < 0.1


def test_calibration_projects_the_scan_into_the_colour_image(drive):
    import imageio.v3 as iio

    calibration = drive.calibration
    assert calibration.projection(2)[0, 0] == pytest.approx(721.5377)
    color = iio.imread(drive.image_path(0))[:, :, :3]
    scene = camera_scene(drive.cloud(0), calibration, color=color)
    assert scene.shape == (375, 1242)
    # The camera sees the road ahead: about 5 % of its pixels get a return (a 64-beam scan).
    assert 0.03 < scene.valid.mean() < 0.08


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-60, 60), st.floats(-179, 179), st.floats(-100, 3000),
                          st.floats(-math.pi, math.pi), st.floats(-1.5, 1.5), st.floats(-math.pi, math.pi)),
                min_size=1, max_size=5))
def test_oxts_poses_are_the_devkit_products(rows):
    oxts = np.array(rows, dtype=np.float64)
    poses = oxts_to_poses(oxts)
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-9)
    scale = math.cos(math.radians(oxts[0, 0]))

    def absolute(row):
        lat, lon, alt, rx, ry, rz = row
        Rx = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)], [0, math.sin(rx), math.cos(rx)]])
        Ry = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
        Rz = np.array([[math.cos(rz), -math.sin(rz), 0], [math.sin(rz), math.cos(rz), 0], [0, 0, 1]])
        t = [scale * lon * math.pi * EARTH_RADIUS_M / 180,
             scale * EARTH_RADIUS_M * math.log(math.tan((90 + lat) * math.pi / 360)), alt]
        pose = np.eye(4)
        pose[:3, :3] = Rz @ Ry @ Rx
        pose[:3, 3] = t
        return pose

    first_inv = np.linalg.inv(absolute(oxts[0]))
    for row, pose in zip(oxts, poses):
        expected = first_inv @ absolute(row)
        np.testing.assert_allclose(pose[:3, :3], expected[:3, :3], atol=1e-9)
        np.testing.assert_allclose(pose[:3, 3], expected[:3, 3], atol=1e-6 * (1 + np.abs(expected[:3, 3]).max()))
        check_pose(pose)


def test_bad_oxts_rows_are_refused():
    with pytest.raises(ValueError, match="oxts must be"):
        oxts_to_poses(np.zeros((0, 6)))
    with pytest.raises(ValueError, match="finite"):
        oxts_to_poses(np.full((1, 6), np.nan))
    with pytest.raises(ValueError, match="85"):
        oxts_to_poses(np.array([[89.0, 0, 0, 0, 0, 0]]))


def _copy_drive(drive_dir, tmp_path, frames=2):
    date = tmp_path / "2011_09_26"
    target = date / drive_dir.name
    for name in ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_imu_to_velo.txt"):
        date.mkdir(parents=True, exist_ok=True)
        shutil.copy(drive_dir.parent / name, date / name)
    for folder, suffix in (("velodyne_points", ".bin"), ("oxts", ".txt")):
        (target / folder / "data").mkdir(parents=True)
        shutil.copy(drive_dir / folder / "timestamps.txt", target / folder / "timestamps.txt")
        for i in range(frames):
            shutil.copy(drive_dir / folder / "data" / f"{i:010d}{suffix}", target / folder / "data")
    return target


def test_malformed_drives_are_refused(drive_dir, tmp_path):
    with pytest.raises(SceneNotFoundError, match="velodyne_points/data"):
        KittiRawDrive(tmp_path)
    target = _copy_drive(drive_dir, tmp_path)
    drive = KittiRawDrive(target)
    assert len(drive) == 2 and drive.image_path(0) is None
    with pytest.raises(IndexError, match=r"\[0, 1\]"):
        drive.points(2)
    with pytest.raises(IndexError):
        drive.points(True)

    (target / "oxts/data/0000000001.txt").write_text("49.0 8.4 114.0\n")
    with pytest.raises(CorruptFileError, match="0000000001.txt must hold 30"):
        KittiRawDrive(target).poses
    (target / "oxts/data/0000000001.txt").unlink()
    with pytest.raises(SceneNotFoundError, match="no OXTS record"):
        KittiRawDrive(target).poses

    with open(target / "velodyne_points/data/0000000001.bin", "r+b") as handle:
        handle.truncate(100)
    with pytest.raises(CorruptFileError, match="not a multiple of 16"):
        drive.points(1)

    (target / "velodyne_points/timestamps.txt").write_text("2011-09-26 13:08:24.957314930\n")
    with pytest.raises(CorruptFileError, match="has 1 lines; 2 frames need 2"):
        KittiRawDrive(target).timestamps
    (target / "velodyne_points/timestamps.txt").write_text("yesterday\nnoon\n")
    with pytest.raises(CorruptFileError, match="line 1.*not a time"):
        KittiRawDrive(target).timestamps

    (target.parent / "calib_velo_to_cam.txt").write_text("R: 1 0 0 0 1 0 0 0 1\n")
    with pytest.raises(CorruptFileError, match="no T line"):
        KittiRawDrive(target).calibration
    (target.parent / "calib_cam_to_cam.txt").write_text("calib_time: 09-Jan-2012 13:57:47\nR_rect_00: 1 2\n")
    with pytest.raises(CorruptFileError, match="R_rect_00 must hold 9"):
        KittiRawDrive(target).calibration

    (target / "velodyne_points/data/notes.txt").write_text("x")
    with pytest.raises(CorruptFileError, match="notes.txt is not a scan"):
        KittiRawDrive(target)
    with pytest.raises(TypeError, match="path must be"):
        KittiRawDrive(3)


def test_an_oxts_record_that_is_no_regular_file_is_refused_unread(drive_dir, tmp_path):
    """A pipe in place of an OXTS record is refused by name (it would block a reader forever), and
    so is a record larger than one line can be."""
    target = _copy_drive(drive_dir, tmp_path)
    record = target / "oxts/data/0000000001.txt"
    record.unlink()
    os.mkfifo(record)
    with pytest.raises(FileRefusedError, match="0000000001.txt"):
        KittiRawDrive(target).poses
    record.unlink()
    record.write_text("1 " * 100_000)
    with pytest.raises(FileRefusedError, match="0000000001.txt"):
        KittiRawDrive(target).poses
