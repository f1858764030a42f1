"""The timing model (eq. 9-12): mirror profiles, scan orders, frame-time bounds, the budget test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan.acquisition import Acquisition
from sparsescan.sampling import sample
from sparsescan.sensor import Stage
from sparsescan.timing import (ScannerModel, _profile_time, frame_timing, max_fps, scan_order, scanner_change_to_fit,
                               timing_by_sampler)

C = 299_792_458.0


def _acquisition(shape, stages, *, values=None, t_pos=None) -> Acquisition:
    """A hand-made acquisition: ``stages`` is a list of index lists, measured in that order."""
    t_pos = t_pos or [0.0] * len(stages)
    records = tuple(Stage(f"stage{i}" if i else "pilot", np.asarray(ix, dtype=np.int64), float(t))
                    for i, (ix, t) in enumerate(zip(stages, t_pos)))
    indices = np.concatenate([np.asarray(ix, dtype=np.int64) for ix in stages]) if stages else np.zeros(0, int)
    if values is None:
        values = np.full(indices.size, 0.5)
    return Acquisition(shape=shape, indices=indices, values=values, stages=records, sampler="test",
                       ratio_target=0.1)


# --- the mirror's velocity profile ----------------------------------------------------------------

def test_profile_durations_triangle_and_trapezoid():
    speed, accel = 100.0, 1000.0  # ramps of 5 degrees each
    # Triangle: 4 degrees never reach full speed: t = 2 sqrt(D / a).
    assert _profile_time(4.0, 4.0, speed, accel) == pytest.approx(2 * math.sqrt(4.0 / accel))
    # Trapezoid: 30 degrees: 0.1 s of ramps + 20 degrees at 100 deg/s = 0.3 s.
    assert _profile_time(30.0, 30.0, speed, accel) == pytest.approx(30.0 / speed + speed / accel)
    # Halfway through the cruise and at the ramp's end.
    assert _profile_time(5.0, 30.0, speed, accel) == pytest.approx(0.1)
    assert _profile_time(15.0, 30.0, speed, accel) == pytest.approx(0.1 + 0.1)
    assert _profile_time(0.0, 30.0, speed, accel) == 0.0


@settings(max_examples=100, deadline=None)
@given(total=st.floats(1e-3, 200.0), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0),
       speed=st.floats(1.0, 1e6), accel=st.floats(1.0, 1e10))
def test_profile_is_monotone_and_bounded(total, a, b, speed, accel):
    low, high = sorted((a * total, b * total))
    t_low, t_high = _profile_time(low, total, speed, accel), _profile_time(high, total, speed, accel)
    duration = _profile_time(total, total, speed, accel)
    assert 0.0 <= t_low <= t_high + 1e-12 <= duration + 2e-12
    # No move is faster than full speed all the way, none slower than the bang-bang limit says.
    assert duration >= total / speed * (1 - 1e-12)
    assert duration <= max(total / speed + speed / accel, 2 * math.sqrt(total / accel)) * (1 + 1e-12)


def test_profile_is_continuous_at_the_ramp_ends():
    speed, accel, total = 100.0, 1000.0, 30.0
    for edge in (5.0, 25.0):
        before = _profile_time(edge - 1e-9, total, speed, accel)
        after = _profile_time(edge + 1e-9, total, speed, accel)
        assert abs(after - before) < 1e-9


# --- the scanner model ----------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    ({"fov_deg": (0.0, 30.0)}, "fov_deg"),
    ({"fov_deg": (200.0, 30.0)}, "fov_deg"),
    ({"fov_deg": (60.0,)}, "fov_deg"),
    ({"max_speed_deg_s": (-1.0, 1.0)}, "max_speed_deg_s"),
    ({"max_accel_deg_s2": (1.0, math.inf)}, "max_accel_deg_s2"),
    ({"settle_s": -1e-6}, "settle_s"),
    ({"t_emit_s": math.nan}, "t_emit_s"),
    ({"speed_of_light_m_s": 0.0}, "speed_of_light_m_s"),
    ({"depth_range_m": (10.0, 1.0)}, "depth_range_m"),
])
def test_scanner_model_validates(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ScannerModel(**kwargs)
    with pytest.raises(TypeError, match="fire_on_the_fly"):
        ScannerModel(fire_on_the_fly="yes")


def test_time_of_flight_is_two_d_over_c_and_no_echo_waits_the_window():
    scanner = ScannerModel(depth_range_m=(1.0, 11.0))
    tof = scanner.time_of_flight_s([0.0, 0.5, 1.0, np.nan])
    assert np.allclose(tof, 2 * np.array([1.0, 6.0, 11.0, 11.0]) / C)


# --- frame timing on hand-made frames -------------------------------------------------------------

def test_single_target_costs_one_move_plus_settle_plus_fixed_times():
    scanner = ScannerModel(fov_deg=(40.0, 30.0), settle_s=1e-5)
    shape = (30, 40)  # one degree per pixel on both axes
    timing = frame_timing(_acquisition(shape, [[3 * 40 + 10]]), scanner, order="as-measured")
    move = max(scanner.move_time_s(10.0, axis=0), scanner.move_time_s(3.0, axis=1))
    tof = 2 * scanner.distance_m(0.5) / C
    fixed = scanner.t_emit_s + scanner.t_calc_s + scanner.t_read_s
    assert timing.t_scan_s == pytest.approx(move + 1e-5)
    assert timing.upper_s == pytest.approx(move + 1e-5 + tof + fixed)
    assert timing.lower_s == pytest.approx(max(move + 1e-5, tof, scanner.t_calc_s))
    assert timing.travel_deg == pytest.approx((10.0, 3.0))
    assert (timing.moves, timing.sweeps, timing.count) == (1, 0, 1)


def test_a_row_is_one_sweep_when_firing_on_the_fly():
    shape = (10, 100)
    row = [5 * 100 + c for c in range(10, 90, 4)]
    flying = ScannerModel(fov_deg=(100.0, 10.0))
    stopping = ScannerModel(fov_deg=(100.0, 10.0), fire_on_the_fly=False)
    fly = frame_timing(_acquisition(shape, [row]), flying, order="as-measured")
    stop = frame_timing(_acquisition(shape, [row]), stopping, order="as-measured")
    approach = max(flying.move_time_s(10.0, axis=0), flying.move_time_s(5.0, axis=1)) + flying.settle_s
    sweep = flying.move_time_s(float(row[-1] - row[0]), axis=0)
    assert fly.t_scan_s == pytest.approx(approach + sweep)
    assert (fly.moves, fly.sweeps) == (1, 1)
    steps = len(row) - 1
    assert stop.t_scan_s == pytest.approx(approach + steps * (stopping.move_time_s(4.0, axis=0) + stopping.settle_s))
    assert stop.moves == len(row) and stop.t_scan_s > fly.t_scan_s
    assert fly.travel_deg == pytest.approx(stop.travel_deg)


def test_a_direction_change_ends_a_sweep():
    shape = (4, 20)
    scanner = ScannerModel(fov_deg=(20.0, 4.0))
    timing = frame_timing(_acquisition(shape, [[2, 6, 10, 8, 4]]), scanner, order="as-measured")
    assert (timing.moves, timing.sweeps) == (2, 2)


def test_t_pos_is_spent_once_per_stage_and_bounds_both_ways():
    shape = (20, 20)
    acq = _acquisition(shape, [[0, 5, 10], [200, 205], []], t_pos=[0.001, 20.0, 0.5])
    timing = frame_timing(acq)
    assert timing.t_pos_s == pytest.approx(20.501)
    # eq. 12: whatever the scanner does, the frame takes at least the sum of t_pos.
    assert timing.lower_s >= 20.501 and timing.upper_s >= timing.lower_s
    assert timing.verdict(1 / 30) == "does not fit"
    assert [s.count for s in timing.stages] == [3, 2, 0]
    assert timing.stages[2].upper_s == pytest.approx(0.5)


def test_fits_and_verdict_follow_the_bounds():
    acq = _acquisition((30, 40), [[0, 13, 400, 777, 1111]])
    timing = frame_timing(acq)
    middle = 0.5 * (timing.lower_s + timing.upper_s)
    assert timing.lower_s < timing.upper_s
    assert timing.verdict(timing.upper_s * 1.01) == "fits"
    assert timing.verdict(middle) == "fits only if pipelined"
    assert timing.verdict(timing.lower_s * 0.99) == "does not fit"
    assert timing.fits(middle, execution="pipelined") and not timing.fits(middle)
    assert max_fps(timing) == pytest.approx(1 / timing.upper_s)
    with pytest.raises(ValueError, match="budget_s"):
        timing.fits(0.0)
    with pytest.raises(ValueError, match="execution"):
        timing.fits(1.0, execution="parallel")


def test_empty_frame_costs_only_its_t_pos():
    timing = frame_timing(_acquisition((8, 8), [[]], t_pos=[0.002]))
    assert timing.count == 0 and timing.upper_s == pytest.approx(0.002) == timing.lower_s


def test_frame_timing_rejects_bad_arguments():
    acq = _acquisition((8, 8), [[1, 2]])
    with pytest.raises(ValueError, match="order"):
        frame_timing(acq, order="zigzag")
    with pytest.raises(TypeError, match="ScannerModel"):
        frame_timing(acq, scanner="fast")
    broken = Acquisition(shape=(8, 8), indices=[1, 2, 3], values=[0.1, 0.2, 0.3],
                         stages=(Stage("pilot", np.array([1, 2]), 0.0),), sampler="x", ratio_target=0.1)
    with pytest.raises(ValueError, match="stages"):
        frame_timing(broken)


# --- scan orders (property tests) -----------------------------------------------------------------

frames = st.integers(4, 24).flatmap(lambda h: st.integers(4, 24).flatmap(lambda w: st.tuples(
    st.just((h, w)),
    st.lists(st.integers(0, h * w - 1), min_size=1, max_size=60, unique=True),
    st.integers(0, 60), st.floats(0.0, 1e-3), st.floats(0.0, 1e-3))))


@settings(max_examples=60, deadline=None)
@given(frame=frames, order=st.sampled_from(["stage-raster", "stage-serpentine", "as-measured", "streaming"]),
       fly=st.booleans(), seed=st.integers(0, 1000))
def test_bounds_hold_and_decompose(frame, order, fly, seed):
    shape, indices, split, pos0, pos1 = frame
    split = min(split, len(indices))
    rng = np.random.default_rng(seed)
    values = np.where(rng.random(len(indices)) < 0.2, np.nan, rng.random(len(indices)))
    acq = _acquisition(shape, [indices[:split], indices[split:]], values=values, t_pos=[pos0, pos1])
    scanner = ScannerModel(fire_on_the_fly=fly)
    timing = frame_timing(acq, scanner, order=order)
    assert timing.count == len(indices)
    assert timing.lower_s <= timing.upper_s + 1e-15
    # Sequential execution is the plain sum of every step (eq. 9-c summed by eq. 10).
    assert timing.upper_s == pytest.approx(timing.t_pos_s + timing.t_scan_s + timing.t_tof_s + timing.t_fixed_s)
    # Pipelined execution still pays the slowest step of each measurement (eq. 9-b).
    assert timing.lower_s >= max(timing.t_pos_s, timing.t_scan_s, timing.t_tof_s) * (1 - 1e-12)
    assert sum(s.count for s in timing.stages) == timing.count
    assert sum(s.upper_s for s in timing.stages) == pytest.approx(timing.upper_s)


@settings(max_examples=60, deadline=None)
@given(frame=frames, seed=st.integers(0, 1000), order=st.sampled_from(["stage-raster", "stage-serpentine"]))
def test_stage_orders_ignore_the_measurement_order_within_a_stage(frame, seed, order):
    shape, indices, split, _, _ = frame
    split = min(split, len(indices))
    stages = [list(indices[:split]), list(indices[split:])]
    shuffled = [list(np.random.default_rng(seed).permutation(s)) for s in stages]
    a = frame_timing(_acquisition(shape, stages), order=order)
    b = frame_timing(_acquisition(shape, shuffled), order=order)
    assert a.upper_s == pytest.approx(b.upper_s) and a.travel_deg == pytest.approx(b.travel_deg)
    visited, stage_of = scan_order(_acquisition(shape, shuffled), order=order)
    # Stage by stage: every pilot position comes before every refinement position.
    assert np.all(np.diff(stage_of) >= 0)
    rows = visited // shape[1]
    for number in (0, 1):
        assert np.all(np.diff(rows[stage_of == number]) >= 0)


def test_serpentine_never_flies_back_on_a_full_grid():
    shape = (12, 30)
    indices = [r * 30 + c for r in range(0, 12, 3) for c in range(0, 30, 3)]
    # A fast axis slow enough that the fly-back, not the row step, decides the row change (with
    # the defaults the slow mirror's step hides it: the axes move at the same time).
    scanner = ScannerModel(max_speed_deg_s=(1e3, 2e4))
    raster = frame_timing(_acquisition(shape, [indices]), scanner, order="stage-raster")
    serpentine = frame_timing(_acquisition(shape, [indices]), scanner, order="stage-serpentine")
    assert serpentine.travel_deg[0] < raster.travel_deg[0]
    assert serpentine.t_scan_s < raster.t_scan_s
    visited, _ = scan_order(_acquisition(shape, [indices]), order="stage-serpentine")
    assert list(visited[10:20]) == sorted(indices[10:20], reverse=True)


# --- with the real samplers -----------------------------------------------------------------------

def test_grid_needs_almost_no_t_pos_and_knn_adds_a_stage(synthetic_scene):
    grid = frame_timing(sample(synthetic_scene, "grid", ratio=0.1))
    knn = frame_timing(sample(synthetic_scene, "knn", ratio=0.1, rng=0))
    assert [s.name for s in grid.stages] == ["pilot"]
    assert [s.name for s in knn.stages] == ["pilot", "refinement"]
    assert grid.t_pos_s < 0.05 and knn.stages[1].t_pos_s > 0.0


def test_timing_by_sampler_reports_each_against_the_budget(synthetic_scene):
    rows = timing_by_sampler(synthetic_scene, samplers=("grid", "knn"), ratio=0.1, fps=30)
    assert [r.sampler for r in rows] == ["grid", "knn"]
    for row in rows:
        assert row.budget_s == pytest.approx(1 / 30)
        assert row.verdict == row.timing.verdict(1 / 30)
        assert row.as_dict()["verdict"] == row.verdict
    with pytest.raises(ValueError, match="fps"):
        timing_by_sampler(synthetic_scene, samplers=("grid",), fps=0)
    with pytest.raises(ValueError, match="samplers"):
        timing_by_sampler(synthetic_scene, samplers=())


def test_a_sweep_does_not_run_across_a_stage_boundary():
    shape = (4, 20)
    scanner = ScannerModel(fov_deg=(20.0, 4.0))
    one_stage = frame_timing(_acquisition(shape, [[2, 6, 10, 14]]), scanner, order="as-measured")
    two_stages = frame_timing(_acquisition(shape, [[2, 6], [10, 14]]), scanner, order="as-measured")
    assert (one_stage.moves, one_stage.sweeps) == (1, 1)
    assert (two_stages.moves, two_stages.sweeps) == (2, 2)
    assert two_stages.t_scan_s > one_stage.t_scan_s


def test_a_target_at_the_home_position_costs_no_move():
    timing = frame_timing(_acquisition((8, 8), [[0]]), order="as-measured")
    assert timing.t_scan_s == 0.0 and timing.moves == 0 and timing.travel_deg == (0.0, 0.0)


def test_bottleneck_names_the_largest_share():
    slow_controller = frame_timing(_acquisition((20, 20), [[0, 5], [200]], t_pos=[0.0, 1.0]))
    assert slow_controller.bottleneck == "t_pos"
    scanning = frame_timing(_acquisition((20, 20), [[21, 399, 40, 380]]), order="as-measured")
    assert scanning.bottleneck == "t_scan"


def test_streaming_order_keeps_the_stages_and_walks_each_row_from_the_nearer_end():
    # Stage 0 ends at column 9 of row 0; stage 1's row 2 starts from its right end (nearer).
    acq = _acquisition((4, 10), [[0, 3, 9], [20, 25, 29], [30, 39]])
    visited, stage_of = scan_order(acq, order="streaming")
    np.testing.assert_array_equal(visited, [0, 3, 9, 29, 25, 20, 30, 39])
    np.testing.assert_array_equal(stage_of, [0, 0, 0, 1, 1, 1, 2, 2])


@pytest.mark.parametrize("parameter", ["fast mirror", "both mirrors"])
def test_the_scanner_change_solved_for_is_the_least_that_fits(parameter):
    rows = [[r * 40 + c for c in range(0, 40, 2)] for r in range(0, 30, 2)]
    acq = _acquisition((30, 40), rows)
    slow = ScannerModel(max_speed_deg_s=(1e4, 1e4), max_accel_deg_s2=(1e7, 1e7))
    timing = frame_timing(acq, slow, order="streaming")
    budget = timing.upper_s / 1.3
    change = scanner_change_to_fit(acq, budget, slow, order="streaming", parameter=parameter)
    if change.needed is None:
        pytest.skip("this frame's fixed times exceed the budget")
    assert change.factor > 1
    axes = (0,) if parameter == "fast mirror" else (0, 1)

    def scaled(factor):
        speed, accel = list(slow.max_speed_deg_s), list(slow.max_accel_deg_s2)
        for axis in axes:
            speed[axis] *= factor
            accel[axis] *= factor
        return ScannerModel(max_speed_deg_s=tuple(speed), max_accel_deg_s2=tuple(accel))

    assert frame_timing(acq, scaled(change.factor), order="streaming").upper_s <= budget
    assert frame_timing(acq, scaled(change.factor * 0.99), order="streaming").upper_s > budget


def test_a_frame_that_fits_needs_no_change_and_an_impossible_one_gets_none():
    acq = _acquisition((4, 10), [[0, 5, 9]])
    assert scanner_change_to_fit(acq, 1.0).factor == 1.0
    assert scanner_change_to_fit(acq, 1e-9).needed is None
    with pytest.raises(ValueError, match="parameter"):
        scanner_change_to_fit(acq, 1.0, parameter="laser")
