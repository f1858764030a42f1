"""Uniform grid sampling (eq. 25-26 with the start offset of Sec. IV-C)."""

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

import sparsescan as ss
from sparsescan.experiments.published import column_label, published_lookup
from sparsescan.sampling.kernel.grid import grid_positions, grid_step

#: The six testbeds' ThirdSize shapes as the Middlebury archives ship them (H, W).
THIRDSIZE_TESTBEDS = {"Aloe": (370, 427), "Art": (370, 463), "Baby2": (370, 413), "Dolls": (370, 463),
                      "Moebius": (370, 463), "Rocks1": (370, 425)}


def test_fig6_grid_step_and_positions():
    assert grid_step(0.1) == pytest.approx(math.sqrt(10))
    # Sec. IV-C: 25 pixels, starting index 2 (1-based) = 1 + step/2 -> an 8 x 8 pilot image.
    assert grid_positions(25, 0.1).tolist() == [1, 4, 7, 11, 14, 17, 20, 23]


@given(length=st.integers(1, 3000), ratio=st.floats(0.001, 0.999))
def test_positions_are_increasing_inside_and_near_the_nominal_density(length, ratio):
    pos = grid_positions(length, ratio)
    step = math.sqrt(1 / ratio)
    assert np.all(np.diff(pos) >= 1)
    if pos.size:
        assert pos[0] == math.floor(step / 2) and pos[-1] <= length - 1
    assert abs(pos.size - length / step) <= 1.0


def test_grid_sample_counts_and_memory():
    scene = ss.scene_from_array(np.linspace(0, 1, 370 * 463).reshape(370, 463))
    acq = ss.sample(scene, "grid", ratio=0.1)
    rows, cols = grid_positions(370, 0.1).size, grid_positions(463, 0.1).size
    assert acq.samples == rows * cols
    assert acq.pattern_bits == 0 and acq.memory_bits(8) == 8 * acq.samples
    assert abs(acq.ratio_achieved - 0.1) < 0.005
    assert acq.stages[0].name == "pilot"


@pytest.mark.parametrize("ratio", [0.0, 1.0, -0.2, 1.5, math.nan, math.inf])
def test_ratio_outside_open_unit_interval_is_refused(ratio):
    scene = ss.scene_from_array(np.zeros((20, 20)))
    with pytest.raises(ValueError, match="ratio"):
        ss.sample(scene, "grid", ratio=ratio)


def test_image_smaller_than_one_grid_step_is_refused():
    scene = ss.scene_from_array(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="too small"):
        ss.sample(scene, "knn", ratio=0.01)


@pytest.mark.parametrize("ratio", [0.05, 0.10, 0.15, 0.20, 0.25])
def test_origin_phase_reproduces_table5_grid_row_to_every_printed_digit(ratio):
    """Table V's "Uniform grid" row is the six-image mean of the achieved ratio in percent, printed
    to four decimals; the origin phase on the ThirdSize images gives it exactly, the centred phase
    does not at 5, 10, 20 and 25 %."""
    paper = published_lookup("V")[("six-image mean", "Uniform grid", column_label(ratio))].value

    def mean_percent(phase):
        return 100 * np.mean([grid_positions(h, ratio, phase).size * grid_positions(w, ratio, phase).size / (h * w)
                              for h, w in THIRDSIZE_TESTBEDS.values()])

    assert round(mean_percent("origin"), 4) == pytest.approx(paper, abs=1e-9)
    if ratio != 0.15:  # at 15 % both phases give the same counts
        assert round(mean_percent("centred"), 4) != pytest.approx(paper, abs=1e-9)


def test_testbed_shapes_match_the_data_when_present():
    from sparsescan.data.errors import SceneNotFoundError

    for name, shape in THIRDSIZE_TESTBEDS.items():
        try:
            scene = ss.load_scene(name)
        except SceneNotFoundError:
            pytest.skip("Middlebury data not installed (SPARSESCAN_DATA)")
        assert scene.shape == shape


def test_origin_phase_positions():
    # MATLAB's 1:step:25 with step sqrt(10), rounded up, 0-based: starts at the first pixel.
    assert grid_positions(25, 0.1, "origin").tolist() == [0, 4, 7, 10, 13, 16, 19, 23]
    assert grid_positions(9, 0.25, "origin").tolist() == [0, 2, 4, 6, 8]
    assert grid_positions(9, 0.25).tolist() == [1, 3, 5, 7]


@given(length=st.integers(1, 3000), ratio=st.floats(0.001, 0.999))
def test_origin_positions_are_ceil_of_i_step_inside_the_axis(length, ratio):
    pos = grid_positions(length, ratio, "origin")
    step = math.sqrt(1 / ratio)
    expected = [math.ceil(i * step) for i in range(length + 1) if math.ceil(i * step) <= length - 1]
    assert pos.tolist() == expected


def test_phase_reaches_the_grid_and_the_knn_pilot_and_is_recorded():
    scene = ss.scene_from_array(np.linspace(0, 1, 60 * 80).reshape(60, 80))
    grid = ss.sample(scene, "grid", ratio=0.25, phase="origin")
    assert grid.params["phase"] == "origin" and grid.indices[0] == 0
    assert "phase" not in ss.sample(scene, "grid", ratio=0.25).params
    knn = ss.sample(scene, "knn", ratio=0.2, phase="origin", rng=0)
    pilot_rows = grid_positions(60, 0.1, "origin")
    assert knn.params["phase"] == "origin"
    assert np.array_equal(np.unique(knn.indices[:knn.stages[0].count] // 80), pilot_rows)


def test_unknown_phase_is_refused():
    scene = ss.scene_from_array(np.zeros((20, 20)))
    with pytest.raises(ValueError, match="phase"):
        ss.sample(scene, "grid", ratio=0.25, phase="middle")


@pytest.mark.parametrize("sampler, options", [("grid", {"ratio": 0.25}),
                                              ("knn", {"ratio": 0.2, "k": 4, "neighbourhood": "square"}),
                                              ("knn-additive", {"pilot_ratio": 0.1, "extra_ratio": 0.05})])
def test_a_frame_of_an_origin_phase_pattern_decodes_to_the_same_positions(sampler, options):
    from sparsescan.container import pack_frame, unpack_frame

    scene = ss.scene_from_array(np.linspace(0, 1, 45 * 70).reshape(45, 70))
    extra = {} if sampler == "grid" else {"rng": 3}
    acq = ss.sample(scene, sampler, phase="origin", **options, **extra)
    frame = unpack_frame(pack_frame(acq))
    assert np.array_equal(np.sort(frame.indices), np.sort(acq.indices))


def test_grid_pattern_is_kept_read_only_and_equals_a_fresh_one():
    from sparsescan.sampling.kernel.grid import grid_axes, grid_indices, grid_pattern

    rows, cols, indices = grid_pattern((37, 53), 0.2, minimum=2, phase="origin")
    fresh_rows, fresh_cols = grid_axes((37, 53), 0.2, minimum=2, phase="origin")
    assert np.array_equal(rows, fresh_rows) and np.array_equal(cols, fresh_cols)
    assert np.array_equal(indices, grid_indices(fresh_rows, fresh_cols, 53))
    assert grid_pattern((37, 53), 0.2, minimum=2, phase="origin")[2] is indices  # kept, not rebuilt
    for array in (rows, cols, indices):
        with pytest.raises(ValueError):
            array[0] = 1
    with pytest.raises(ValueError, match="phase"):
        grid_pattern((37, 53), 0.2, phase="sideways")
    # Other spellings of the same arguments find the same pattern; bad ones are still refused.
    assert grid_pattern([37, 53], np.float64(0.2), minimum=2, phase="origin")[2].tolist() == indices.tolist()
    for _ in range(2):
        with pytest.raises(ValueError, match="ratio"):
            grid_pattern((37, 53), 1.5)
    # Only the last 16 computed are kept.
    for n in range(20):
        grid_pattern((37 + n, 53), 0.2)
    assert grid_pattern((37, 53), 0.2, minimum=2, phase="origin")[2] is not indices
