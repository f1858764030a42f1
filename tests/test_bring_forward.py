"""Bringing the previous frame forward: exact where the motion is known exactly (no motion, a turn
by whole columns of a full-turn layout), the z-buffer's nearest return, the holes filled, the
no-returns estimated from the samples, and the shared drive's frames predicted within centimetres
at the median."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan.data.kitti_raw import KittiRawDrive
from sparsescan.data.range_image import RangeImageGeometry
from sparsescan.sampling.bring_forward import (bring_forward, fill_from_nearest, no_returns_from_samples,
                                               relative_pose)

def full_turn_layout(height=8, width=90):
    elevation = np.repeat(np.radians(np.linspace(10.0, -20.0, height))[:, None], width, axis=1)
    return RangeImageGeometry(azimuth_max_deg=180.0, azimuth_step_deg=360.0 / width, elevation_rad=elevation,
                              beam_of_row=np.arange(height))


def yaw(degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    pose = np.eye(4)
    pose[:2, :2] = [[c, -s], [s, c]]
    return pose


@settings(max_examples=40, deadline=None)
@given(st.integers(-89, 89), st.integers(0, 2**31 - 1))
def test_a_turn_by_whole_columns_shifts_the_image_by_those_columns(columns, seed):
    layout = full_turn_layout()
    rng = np.random.default_rng(seed)
    range_m = rng.uniform(1.0, 50.0, layout.shape)
    no_return = rng.random(layout.shape) < 0.2
    # The sensor turns left by `columns` steps: a point keeps its place in the world, so in the
    # sensor's frame it is `columns` steps further right (columns count from the left).
    relative = relative_pose(np.eye(4), yaw(columns * 360.0 / layout.shape[1]))
    predicted = bring_forward(np.where(no_return, 1.0, range_m), no_return, layout, relative)
    expected = np.roll(np.where(no_return, np.nan, range_m), columns, axis=1)
    np.testing.assert_allclose(predicted.range_m, expected, rtol=1e-12)
    assert predicted.landed.all()


def test_no_motion_gives_the_frame_back_and_the_nearest_return_wins():
    layout = full_turn_layout()
    range_m = np.full(layout.shape, 30.0)
    no_return = np.zeros(layout.shape, dtype=bool)
    no_return[0, :5] = True
    same = bring_forward(np.where(no_return, 1.0, range_m), no_return, layout, np.eye(4))
    assert np.isnan(same.range_m[0, :5]).all()
    np.testing.assert_allclose(same.range_m[~no_return], 30.0, rtol=1e-12)
    # A step straight ahead: the cell ahead (azimuth 0, the middle column) sees its own point
    # nearer; what was behind the sensor falls away, nearest first.
    ahead = relative_pose(np.eye(4), np.array([[1, 0, 0, 2.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]))
    moved = bring_forward(range_m, np.zeros(layout.shape, dtype=bool), layout, ahead)
    middle = layout.shape[1] // 2
    assert moved.range_m[3, middle] < 30.0 and moved.range_m[3, 0] > 30.0


def test_holes_take_a_landed_cell_of_their_row_or_of_the_nearest_row():
    values = np.array([[np.nan, 1.0, np.nan, np.nan, 4.0], [np.nan] * 5, [7.0, np.nan, np.nan, np.nan, np.nan]])
    landed = np.isfinite(values)
    filled = fill_from_nearest(values, landed)
    assert filled[0].tolist() == [1.0, 1.0, 1.0, 4.0, 4.0]
    assert filled[1].tolist() == filled[0].tolist()  # the nearest row with a landed cell (ties: the upper)
    assert filled[2].tolist() == [7.0] * 5
    # What a disocclusion uncovers lies behind: the farther neighbour, a no-return losing to a number.
    values = np.array([[2.0, np.nan, np.nan, 9.0, np.nan, np.nan, np.nan, 3.0]])
    landed = np.array([[True, False, False, True, True, False, False, True]])
    farther = fill_from_nearest(values, landed, prefer="farther")
    assert farther[0, :4].tolist() == [2.0, 9.0, 9.0, 9.0] and np.isnan(farther[0, 4])
    assert farther[0, 5:].tolist() == [3.0, 3.0, 3.0]
    with pytest.raises(ValueError, match="prefer"):
        fill_from_nearest(values, landed, prefer="middle")


def test_no_returns_come_from_the_nearest_sample():
    shape = (4, 6)
    indices = np.array([0, 5, 18, 23])
    values = np.array([0.5, np.nan, 0.5, np.nan])
    mask = no_returns_from_samples(shape, indices, values)
    assert mask[0, 5] and mask[3, 5] and not mask[0, 0] and not mask[3, 0]
    assert not no_returns_from_samples(shape, indices[[0, 2]], values[[0, 2]]).any()
    with pytest.raises(ValueError, match="indices must lie"):
        no_returns_from_samples(shape, [24], [0.1])



@settings(max_examples=60, deadline=None)
@given(st.integers(1, 12), st.integers(1, 12), st.floats(0.05, 1.0), st.floats(0.0, 1.0), st.integers(0, 2**31 - 1))
def test_no_returns_are_the_nearest_samples_silence_eroded_by_the_3x3_square(height, width, share, silent_share,
                                                                               seed):
    """The estimate is scipy's nearest-sample map of the silent samples, eroded by the 3 x 3
    square with outside the frame silent (the library formulation it was written as)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    size = height * width
    indices = np.flatnonzero(rng.random(size) < share)
    if indices.size == 0:
        indices = np.array([int(rng.integers(size))])
    values = np.where(rng.random(indices.size) < silent_share, np.nan, 1.0)
    missing = np.zeros(size, bool)
    missing[indices[np.isnan(values)]] = True
    unsampled = np.ones(size, bool)
    unsampled[indices] = False
    nearest = ndimage.distance_transform_edt(unsampled.reshape(height, width), return_distances=False,
                                             return_indices=True)
    expected = ndimage.binary_erosion(missing.reshape(height, width)[nearest[0], nearest[1]],
                                      structure=np.ones((3, 3), bool), border_value=1)
    assert np.array_equal(no_returns_from_samples((height, width), indices, values), expected)

def test_bad_arguments_are_refused():
    layout = full_turn_layout()
    with pytest.raises(TypeError, match="RangeImageGeometry"):
        bring_forward(np.ones((2, 2)), np.zeros((2, 2), bool), object(), np.eye(4))
    with pytest.raises(ValueError, match="layout's shape"):
        bring_forward(np.ones((2, 2)), np.zeros((2, 2), bool), layout, np.eye(4))
    with pytest.raises(ValueError, match="finite and > 0"):
        bring_forward(np.zeros(layout.shape), np.zeros(layout.shape, bool), layout, np.eye(4))
    with pytest.raises(ValueError, match="relative"):
        bring_forward(np.ones(layout.shape), np.zeros(layout.shape, bool), layout, np.ones((4, 4)))


def test_the_drive_is_predicted_within_centimetres_at_the_median(raw_drive_dir):
    drive = KittiRawDrive(raw_drive_dir)
    before, now = drive.range_scene(4), drive.range_scene(5)
    range_m = before.depth * before.unit_scale
    no_return = ~np.isfinite(range_m)
    predicted = bring_forward(np.where(no_return, 1.0, range_m), no_return, before.geometry,
                              relative_pose(before.pose, now.pose))
    truth = now.depth * now.unit_scale
    both = predicted.returns & np.isfinite(truth)
    unmoved = np.isfinite(range_m) & np.isfinite(truth)
    # Measured: 7 cm at the median brought forward (the 1 m the car moved not brought: the same).
    assert np.median(np.abs(predicted.range_m[both] - truth[both])) < 0.15
    assert np.mean(np.abs(predicted.range_m[both] - truth[both])) < np.mean(np.abs(range_m - truth)[unmoved])
    assert (predicted.returns == np.isfinite(truth)).mean() > 0.8


def test_a_no_return_regions_border_is_left_plannable():
    """Only cells whose whole 3 x 3 neighbourhood is taken for no-returns stay no-returns: the
    border with the returns is known only to within the sample spacing."""
    shape = (9, 12)
    rows, cols = np.mgrid[0:9:2, 0:12:2]
    indices = (rows * 12 + cols).ravel()
    values = np.where(cols.ravel() >= 6, np.nan, 0.5)
    mask = no_returns_from_samples(shape, indices, values)
    nearest_silent = np.zeros(shape, bool)
    nearest_silent[:, 6:] = True  # the samples at columns 6, 8, 10 are silent; ties at 5 go to column 4's
    assert mask[:, 7:].all() and not mask[:, :7].any()  # column 6, beside column 5's returns, is undecided
    assert np.array_equal(mask | (nearest_silent & ~mask), nearest_silent)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-8.0 * math.pi, 8.0 * math.pi, allow_nan=False), min_size=1, max_size=40),
       st.integers(0, 2**31 - 1))
def test_the_azimuth_wrap_is_np_mod_bit_for_bit(values, seed):
    from sparsescan.sampling.bring_forward import _wrap_turn

    turn = 2.0 * math.pi
    # Beside the drawn values, the edges of the fast range: 0, -0, +-2 pi and their neighbours, tiny negatives.
    edges = [0.0, -0.0, turn, -turn, np.nextafter(turn, 0.0), np.nextafter(-turn, 0.0), -1e-17, -5e-324,
             np.nextafter(2.0 * turn, 0.0)]
    rng = np.random.default_rng(seed)
    for offset in (np.array(values), np.array(edges), rng.uniform(-turn, 2.0 * turn, 64)):
        expected = np.mod(offset, turn)
        wrapped = _wrap_turn(offset.copy())
        assert np.array_equal(expected, wrapped) and np.array_equal(np.signbit(expected), np.signbit(wrapped))
