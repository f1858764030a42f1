"""Scene validation and the simulated LiDAR's bookkeeping."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sparsescan as ss
from sparsescan.scene import Scene
from sparsescan.sensor import SimulatedLidar


def make_scene():
    depth = np.linspace(0, 1, 20).reshape(4, 5)
    depth[1, 1] = np.nan
    return ss.scene_from_array(depth)


def test_measure_records_stages_and_returns_nan_for_no_echo():
    ticks = iter([0.0, 1.0, 1.0, 3.5, 3.5])
    lidar = SimulatedLidar(make_scene(), clock=lambda: next(ticks))
    first = lidar.measure([0, 6], stage="pilot")
    second = lidar.measure(np.array([2]), stage="refinement")
    assert first[0] == 0.0 and np.isnan(first[1]) and second[0] == pytest.approx(2 / 19)
    assert [s.name for s in lidar.stages] == ["pilot", "refinement"]
    assert [s.t_pos_s for s in lidar.stages] == [1.0, 2.5]
    assert lidar.measured_mask.sum() == 3


@pytest.mark.parametrize("indices, error, message", [
    ([20], ValueError, "in \\[0, 20\\)"),
    ([-1], ValueError, "in \\[0, 20\\)"),
    ([3, 3], ValueError, "repeat"),
    ([[1, 2]], ValueError, "1-D"),
    ([1.5], TypeError, "integers"),
])
def test_measure_refuses_bad_indices(indices, error, message):
    with pytest.raises(error, match=message):
        SimulatedLidar(make_scene()).measure(indices)


def test_measure_refuses_an_index_measured_in_an_earlier_stage():
    lidar = SimulatedLidar(make_scene())
    lidar.measure([4])
    with pytest.raises(ValueError, match="already measured"):
        lidar.measure([4, 5])


@pytest.mark.parametrize("depth, message", [
    (np.zeros(5), "2-D"),
    (np.zeros((2, 2, 2)), "2-D"),
    (np.full((3, 3), np.nan), "no valid pixel"),
    (np.full((3, 3), 2.0), r"\[0, 1\]"),
    (np.array([[0.1, np.inf]]), "inf"),
    (np.array([["a", "b"]]), "real numbers"),
    (np.ones((2, 2), dtype=complex), "complex|real"),
])
def test_scene_refuses_bad_arrays(depth, message):
    with pytest.raises((ValueError, TypeError), match=message):
        ss.scene_from_array(depth)


def test_unknown_policy_round_trip():
    scene = make_scene()
    zero = scene.with_unknown_policy("zero")
    assert zero.valid.all() and zero.depth[1, 1] == 0.0 and zero.unknown_policy == "zero"
    back = zero.with_unknown_policy("mask")
    assert not back.valid[1, 1] and np.isnan(back.depth[1, 1])
    with pytest.raises(ValueError, match="unknown_policy"):
        scene.with_unknown_policy("interpolate")


def test_scene_is_read_only_and_converts_units():
    scene = Scene(depth=np.full((2, 2), 0.5), valid=np.ones((2, 2), bool), unit="m", unit_scale=80.0, unit_offset=1.0)
    with pytest.raises(ValueError):
        scene.depth[0, 0] = 1.0
    assert scene.to_original(0.5) == pytest.approx(41.0)


# --- the sensor's checks, O(samples) now, refuse exactly what they refused before -------------

class SetModel:
    """The sensor's rules written the slow, obvious way: a Python set of measured pixels."""

    def __init__(self, size):
        self.size, self.measured = size, set()

    def measure(self, indices):
        indices = [int(i) for i in indices]
        bad = [i for i in indices if not 0 <= i < self.size]
        if bad:
            return ("range", bad[0])
        if len(set(indices)) != len(indices):
            return ("repeat", None)
        earlier = [i for i in indices if i in self.measured]
        if earlier:
            return ("earlier", earlier[0])
        self.measured.update(indices)
        return None


def outcome(lidar, indices):
    try:
        values = lidar.measure(np.asarray(indices, dtype=np.int64))
    except ValueError as error:
        text = str(error)
        if "must be in [0," in text:
            return ("range", int(text.rsplit(" ", 1)[1]))
        if "must not repeat within one measurement call" in text:
            return ("repeat", None)
        if "already measured in an earlier stage" in text:
            return ("earlier", int(text.split()[1]))
        raise
    assert np.array_equal(values, lidar._scene.depth.ravel()[np.asarray(indices, dtype=np.int64)], equal_nan=True)
    return None


calls = st.lists(st.lists(st.integers(-3, 23), max_size=30), min_size=1, max_size=6)


@settings(max_examples=300, deadline=None)
@given(calls=calls)
def test_measure_refuses_what_a_set_model_refuses_call_after_call(calls):
    # Indices from -3 to 23 on 20 pixels: out of range, repeats within a call and across calls,
    # increasing (the fast path) and shuffled orders all occur.
    lidar, model = SimulatedLidar(make_scene()), SetModel(20)
    accepted = []
    for indices in calls:
        expected = model.measure(indices)
        assert outcome(lidar, indices) == expected, indices
        if expected is None:
            accepted.append(list(indices))
    assert [list(s.indices) for s in lidar.stages] == accepted
    assert set(np.flatnonzero(lidar.measured_mask)) == model.measured


@settings(max_examples=100, deadline=None)
@given(order=st.permutations(list(range(20))), split=st.integers(0, 20), repeat=st.integers(0, 19))
def test_a_repeat_is_found_wherever_it_hides(order, split, repeat):
    lidar = SimulatedLidar(make_scene())
    lidar.measure(order[:split])
    rest = order[split:]
    if rest:
        with pytest.raises(ValueError, match="repeat"):
            lidar.measure(rest + [rest[repeat % len(rest)]])
    if split:
        with pytest.raises(ValueError, match="already measured"):
            lidar.measure(rest + [order[repeat % split]])
    # A refused call changes nothing: the rest is still measurable.
    lidar.measure(rest)
    assert lidar.measured_mask.all()


def test_sensors_of_other_sizes_between_calls_do_not_confuse_the_repeat_check():
    small, large = SimulatedLidar(make_scene()), SimulatedLidar(ss.scene_from_array(np.zeros((40, 50))))
    small.measure([5, 3])
    large.measure([1999, 7, 3])
    with pytest.raises(ValueError, match="repeat"):
        small.measure([9, 8, 9])
    with pytest.raises(ValueError, match="already measured"):
        small.measure([9, 5])
    small.measure([9, 8])
    assert np.flatnonzero(small.measured_mask).tolist() == [3, 5, 8, 9]


def test_measure_keeps_its_own_copy_of_the_indices():
    lidar = SimulatedLidar(make_scene())
    indices = np.array([4, 2, 9])
    lidar.measure(indices)
    indices[0] = 7
    assert lidar.stages[0].indices.tolist() == [4, 2, 9] and not lidar.stages[0].indices.flags.writeable
    with pytest.raises(ValueError, match="already measured"):
        lidar.measure([2])


def test_the_oracle_alone_is_handed_the_ground_truth_read_only():
    scene = make_scene()
    truth = SimulatedLidar(scene).ground_truth_for_oracle()
    assert np.array_equal(truth, scene.depth, equal_nan=True) and not truth.flags.writeable
    with pytest.raises(ValueError):
        truth.setflags(write=True)
    oracle = ss.sample(ss.scene_from_array(np.linspace(0, 1, 400).reshape(20, 20)), "oracle",
                       ratio=0.2, rng=3)
    assert oracle.info["needs_ground_truth"] and [s.name for s in oracle.stages] == ["refinement"]


@settings(max_examples=200, deadline=None)
@given(calls=calls)
def test_the_kernel_and_numpy_sensors_agree_call_after_call(calls):
    import sparsescan.sensor as sensor
    if sensor._native_measure is None:
        pytest.skip("the Rust kernel is not built")
    native = SimulatedLidar(make_scene())
    kernel = sensor._native_measure
    sensor._native_measure = None
    try:
        reference = SimulatedLidar(make_scene())
        expected = []
        for indices in calls:
            expected.append(outcome(reference, indices))
    finally:
        sensor._native_measure = kernel
    assert [outcome(native, indices) for indices in calls] == expected
    assert [s.indices.tolist() for s in native.stages] == [s.indices.tolist() for s in reference.stages]
    np.testing.assert_array_equal(native.measured_mask, reference.measured_mask)


def test_the_kernel_path_takes_any_integer_dtype_and_refuses_floats_like_numpy():
    lidar = SimulatedLidar(make_scene())
    values = lidar.measure(np.array([3, 1], dtype=np.uint8))
    assert lidar.stages[0].indices.dtype == np.int64 and values.tolist() == [0.15789473684210525,
                                                                              0.05263157894736842]
    with pytest.raises(TypeError, match="must be integers"):
        lidar.measure(np.array([2.0]))
    with pytest.raises(ValueError, match="1-D"):
        lidar.measure(np.array([[2]]))
    with pytest.raises(ValueError, match=r"must be in \[0, 20\)"):
        lidar.measure(np.array([2**64 - 1], dtype=np.uint64))


# --- the record: one buffer of every index and value, the stages views of it ---------------

@settings(max_examples=100, deadline=None)
@given(calls=calls, reserve=st.one_of(st.none(), st.integers(0, 40)))
def test_the_record_is_the_stages_end_to_end_whether_reserved_or_grown(calls, reserve):
    lidar = SimulatedLidar(make_scene())
    if reserve is not None:
        lidar.reserve(reserve)
    returned = []
    for indices in calls:
        try:
            returned.append(lidar.measure(np.asarray(indices, dtype=np.int64)))
        except ValueError:
            pass
    record = lidar.measured_indices
    stages = [s.indices for s in lidar.stages]
    assert record.tolist() == [i for s in stages for i in s.tolist()]
    truth = make_scene().depth.ravel()
    np.testing.assert_array_equal(lidar.measured_values, truth[record])
    # Values handed out before the record grew still hold what was measured.
    np.testing.assert_array_equal(np.concatenate([np.zeros(0)] + returned), lidar.measured_values)
    for array in [record, lidar.measured_values, *stages, *returned]:
        assert not array.flags.writeable
    # After any growth, the stages are views of the one record the frame keeps.
    assert all(np.shares_memory(s, record) for s in stages if s.size)


def test_a_reserved_record_is_allocated_once():
    lidar = SimulatedLidar(make_scene())
    lidar.reserve(6)
    first = lidar.measure([1, 2, 3])
    lidar.measure([7, 8, 9])
    assert np.shares_memory(first, lidar.measured_values)  # no growth copied the record away
    lidar.reserve(10**9)  # capped at the scene's 20 pixels
    lidar.measure(list(range(10, 20)))
    assert lidar.measured_indices.size == 16


@pytest.mark.parametrize("samples", [-1, 2.5, True, "4", None])
def test_reserve_refuses_what_is_not_a_count(samples):
    with pytest.raises(ValueError, match="samples must be an integer >= 0"):
        SimulatedLidar(make_scene()).reserve(samples)


def test_an_acquisition_measured_by_the_sensor_holds_its_record_without_a_copy():
    from sparsescan.acquisition import Acquisition

    lidar = SimulatedLidar(make_scene())
    lidar.measure([4, 2], stage="pilot")
    lidar.measure([9], stage="refinement")
    acquisition = Acquisition.measured_by(lidar, sampler="test", ratio_target=0.15)
    assert acquisition.indices.tolist() == [4, 2, 9] and acquisition.pilot_samples == 2
    assert np.shares_memory(acquisition.indices, lidar.measured_indices)
    assert [s.name for s in acquisition.stages] == ["pilot", "refinement"]


def test_an_acquisition_is_frozen_holds_read_only_arrays_and_round_trips():
    import dataclasses
    import pickle

    from sparsescan.acquisition import Acquisition

    indices, values = np.array([3, 1], dtype=np.int32), np.array([0.5, 0.25])
    acquisition = Acquisition(shape=(np.int64(2), 3), indices=indices, values=values, stages=(), sampler="test",
                              ratio_target=0.3)
    assert acquisition.indices.dtype == np.int64 and not acquisition.indices.flags.writeable
    assert acquisition.values is values and not values.flags.writeable  # made read-only in place
    assert acquisition.shape == (2, 3) and type(acquisition.shape[0]) is int
    assert acquisition.params == {} and acquisition.info == {} and acquisition.pattern_kind == "full"
    other = Acquisition(shape=(2, 3), indices=[0], values=[1.0], stages=(), sampler="test", ratio_target=0.3)
    assert other.params is not acquisition.params  # each frame its own dict
    with pytest.raises(dataclasses.FrozenInstanceError):
        acquisition.sampler = "other"  # type: ignore[misc]
    moved = dataclasses.replace(acquisition, sampler="moved")
    assert moved.sampler == "moved" and moved.indices.tolist() == [3, 1]
    copied = pickle.loads(pickle.dumps(acquisition))
    assert copied.indices.tolist() == [3, 1] and copied.shape == (2, 3) and copied.ratio_target == 0.3
    with pytest.raises(ValueError, match="pattern_kind must be one of"):
        Acquisition(shape=(2, 3), indices=[0], values=[1.0], stages=(), sampler="t", ratio_target=0.3,
                    pattern_kind="bits")
    with pytest.raises(ValueError, match="1-D arrays of the same length"):
        Acquisition(shape=(2, 3), indices=[0, 1], values=[1.0], stages=(), sampler="t", ratio_target=0.3)


def test_the_kernel_refuses_a_record_without_room_from_its_start():
    import sparsescan.sensor as sensor
    if sensor._native_measure is None:
        pytest.skip("the Rust kernel is not built")
    depth = np.zeros(10)
    room = "record_indices and record_values must have one length, with room for len\\(indices\\) = 2"
    with pytest.raises(ValueError, match=room + " entries from start = 2; got lengths 3 and 3"):
        sensor._native_measure(np.array([1, 2]), depth, np.zeros(10, bool), np.empty(3, np.int64), np.empty(3), 2)
    with pytest.raises(ValueError, match=room + " entries from start = 0; got lengths 3 and 2"):
        sensor._native_measure(np.array([1, 2]), depth, np.zeros(10, bool), np.empty(3, np.int64), np.empty(2), 0)
    with pytest.raises(ValueError, match="room for len\\(indices\\) = 1 entries from start = 4611686018427387904"):
        # a start past the end has no room either
        sensor._native_measure(np.array([1]), depth, np.zeros(10, bool), np.empty(3, np.int64), np.empty(3), 2**62)
    with pytest.raises(ValueError, match="measured must have len\\(depth\\) = 10"):
        sensor._native_measure(np.array([1, 2]), depth, np.zeros(9, bool), np.empty(2, np.int64), np.empty(2), 0)
    record_indices, record_values = np.full(4, -1, np.int64), np.full(4, -1.0)
    assert sensor._native_measure(np.array([3, 5]), np.arange(10.0), np.zeros(10, bool), record_indices,
                                  record_values, 1)
    assert record_indices.tolist() == [-1, 3, 5, -1] and record_values.tolist() == [-1.0, 3.0, 5.0, -1.0]
