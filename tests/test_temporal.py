"""The temporal samplers on the shared drive: one sweep, the budget spent exactly, the fallbacks to
k-NN, the floor grid's bound on a wrong prediction (a pose off by 2 m, a frame of another drive
spliced in), a plan a receiver rebuilds, and no sampler reading a cell it did not measure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import sparsescan as ss
from sparsescan.acquisition import Acquisition
from sparsescan.data import read_kitti_bin
from sparsescan.data.kitti_raw import KittiRawDrive
from sparsescan.data.range_image import range_image_scene
from sparsescan.metrics import score
from sparsescan.pipeline import run_frame
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling.bring_forward import predict_from_previous
from sparsescan.sampling.kernel.grid import grid_pattern
from sparsescan.sampling.registry import SAMPLERS
from sparsescan.sampling.temporal import budget_count, plan_cells, replan_temporal
from sparsescan.sensor import SimulatedLidar

OTHER_DRIVE_SCAN = "kitti/object/training/velodyne/000000.bin"


@pytest.fixture(scope="module")
def drive(raw_drive_dir):
    return KittiRawDrive(raw_drive_dir)


@pytest.fixture(scope="module")
def frames(drive):
    return [drive.range_scene(i) for i in (6, 7)]


@pytest.fixture(scope="module")
def previous(frames):
    """Frame 6 as the frame loop hands it on: the k-NN frame's decoded reconstruction."""
    return run_frame(frames[0], "knn", "biharmonic", sampler_options={"ratio": 0.1}, rng=0).previous()


def temporal(scene, previous, *, name="temporal", ratio=0.1, **options):
    entry = SAMPLERS[name]
    return entry.run(SimulatedLidar(scene), entry.options_from({"ratio": ratio, **options}), 0, previous)


def rmse_of(acquisition, scene):
    depth, _ = reconstruct(acquisition, method="biharmonic")
    return score(depth, scene)["rmse"]


@pytest.mark.parametrize("ratio", [0.05, 0.1, 0.2])
def test_one_sweep_spends_the_budget_exactly(frames, previous, ratio):
    acquisition = temporal(frames[1], previous, ratio=ratio)
    assert [stage.name for stage in acquisition.stages] == ["sweep"]
    assert acquisition.samples == budget_count(ratio, frames[1].depth.size) == int(ratio * 65 * 502 + 0.5)
    assert np.all(np.diff(acquisition.indices) > 0)  # one raster sweep
    assert acquisition.info["fallback"] is None and acquisition.info["grid_samples"] > 0


def test_the_planner_beats_knn_on_the_next_frame(frames, previous):
    knn = SAMPLERS["knn"]
    knn_rmse = rmse_of(knn.run(SimulatedLidar(frames[1]), knn.options_from({"ratio": 0.1}), 0), frames[1])
    assert rmse_of(temporal(frames[1], previous), frames[1]) < knn_rmse


@pytest.mark.parametrize("name", ["temporal", "temporal-knn"])
def test_nothing_to_bring_forward_falls_back_to_knn(frames, previous, name):
    scene = frames[1]
    cases = {
        "first frame": (scene, None),
        "lost pose": (dataclasses.replace(scene, pose=None), previous),
        "scene cut": (dataclasses.replace(scene, timestamp=scene.timestamp + 5.0), previous),
    }
    for reason, (frame, before) in cases.items():
        acquisition = temporal(frame, before, name=name)
        # The k-NN sampler's frame, its S_eta stored: the receiver rebuilds it without a prediction.
        assert acquisition.sampler == name and acquisition.info["fallback"] == reason
        assert acquisition.params["fallback"] == reason and acquisition.pattern_code is not None
        assert [stage.name for stage in acquisition.stages] == ["pilot", "refinement"]
    jumped = scene.pose.copy()
    jumped[0, 3] += 30.0
    assert temporal(dataclasses.replace(scene, pose=jumped), previous, name=name).info["fallback"] == "scene cut"


def test_a_wrong_prediction_stays_within_the_floor_grids_bound(data_dir, drive, frames, previous):
    """The stated bound: never worse than the grid at floor_share * xi (the planned cells add to it)."""
    if not (data_dir / OTHER_DRIVE_SCAN).is_file():
        pytest.skip("the KITTI object frame is not in the test data")
    scene = frames[1]
    off = scene.pose.copy()
    off[:3, 3] += [2.0, 0.0, 0.0]  # the pose off by 2 m
    other = range_image_scene(read_kitti_bin(data_dir / OTHER_DRIVE_SCAN), layout=scene.geometry,
                              pose=scene.pose, timestamp=scene.timestamp, name="spliced")
    grid = SAMPLERS["grid"]
    for frame in (dataclasses.replace(scene, pose=off), other):
        for share in (0.3, 0.5):
            planned = temporal(frame, previous, floor_share=share)
            assert planned.info["fallback"] is None  # nothing tells the planner that the prediction is wrong
            floor = grid.run(SimulatedLidar(frame), grid.options_from({"ratio": share * 0.1}))
            assert rmse_of(planned, frame) <= rmse_of(floor, frame)


def prediction_of(scene, previous):
    prediction, reason = predict_from_previous(previous, shape=scene.shape, pose_now=scene.pose,
                                               timestamp_now=scene.timestamp)
    assert reason == ""
    return prediction


@pytest.mark.parametrize("ratio", [0.1, 0.2])
def test_never_on_a_cell_predicted_to_give_no_return_by_default(frames, previous, ratio):
    """The issue's letter: the default plans no predicted no-return; "undecided" plans some at the
    borders of no-return regions (and only there: beside a predicted return in the row)."""
    scene = frames[1]
    no_return = ~prediction_of(scene, previous).returns.ravel()
    grid = set(grid_pattern(scene.shape, SAMPLERS["temporal"].options_from({"ratio": ratio}).floor_share * ratio)[2].tolist())
    for borders in ("no-return", "undecided"):
        sent = temporal(scene, previous, ratio=ratio, borders=borders)
        assert sent.params["borders"] == borders and sent.samples == budget_count(ratio, scene.depth.size)
        planned = np.array(sorted(set(sent.indices.tolist()) - grid), dtype=np.int64)
        on_no_return = planned[no_return[planned]]
        if borders == "no-return":
            assert on_no_return.size == 0
        else:
            assert on_no_return.size > 0
            width = scene.shape[1]
            col = on_no_return % width
            left = np.where(col > 0, on_no_return - 1, on_no_return)
            right = np.where(col < width - 1, on_no_return + 1, on_no_return)
            assert np.all(~no_return[left] | ~no_return[right])


def test_the_border_rule_is_a_checked_option(frames, previous):
    with pytest.raises(ValueError, match="borders"):
        temporal(frames[1], previous, borders="maybe")


@pytest.mark.parametrize("choice", [{"borders": "no-return"}, {"borders": "undecided"},
                                    {"hardness": "error"}, {"hardness": "gradient"}])
def test_a_receiver_rebuilds_the_plan_from_what_it_holds(frames, previous, choice):
    scene = frames[1]
    sent = temporal(scene, previous, **choice)
    assert all(sent.params[key] == value for key, value in choice.items())
    if "hardness" in choice:  # another measure places the rest elsewhere
        assert not np.array_equal(sent.indices, temporal(scene, previous).indices)
    options = sent.params
    rebuilt, _ = plan_cells(prediction_of(scene, previous), scene.shape, 0.1, floor_share=options["floor_share"],
                            hardness=options["hardness"], scale=previous.unit_scale, rounds=options["rounds"],
                            borders=options["borders"])
    assert np.array_equal(rebuilt, sent.indices)
    assert np.array_equal(replan_temporal(scene.shape, options, previous=previous, pose=scene.pose,
                                          timestamp=scene.timestamp), sent.indices)


@pytest.mark.parametrize("name", sorted(name for name, entry in SAMPLERS.items() if not entry.needs_ground_truth))
def test_no_sampler_reads_a_cell_it_did_not_measure(name, frames, previous):
    """The leak test: truth changed at every cell a sampler did not measure changes nothing it does."""
    entry = SAMPLERS[name]
    if entry.uses_previous:
        scene, before, options = frames[1], previous, {"ratio": 0.1}
    else:
        planes = ss.load_scene("synthetic/planes?seed=4&shape=48x64").depth
        scene = ss.scene_from_array(planes, color=np.dstack([planes, 1 - planes, planes ** 2]))
        before = None
        options = {"pilot_ratio": 0.1, "extra_ratio": 0.05} if name == "knn-additive" else {"ratio": 0.2}
        if name.startswith("twostage"):
            options["reconstructor"] = "nearest"
    record = entry.options_from(options)
    first = entry.run(SimulatedLidar(scene), record, 5, before)
    depth = np.random.default_rng(1).uniform(0.0, 1.0, scene.shape)
    depth[np.random.default_rng(2).random(scene.shape) < 0.2] = np.nan
    depth.ravel()[first.indices] = first.values
    altered = dataclasses.replace(scene, depth=depth, valid=np.isfinite(depth),
                                  metadata={**scene.metadata, "original_valid": np.isfinite(depth)})
    second = entry.run(SimulatedLidar(altered), record, 5, before)
    assert np.array_equal(first.indices, second.indices)
    assert np.array_equal(first.values, second.values, equal_nan=True)
    assert isinstance(second, Acquisition)


@pytest.mark.parametrize("name", ["temporal", "temporal-knn"])
def test_a_receiver_unpacks_the_sequence_with_only_its_previous_frame_and_the_pose(drive, name):
    """The temporal frame kind: 0 pattern bits; the receiver rebuilds each plan from its own
    previous decoded frame (reconstruction, samples), the layout and the pose and time."""
    from sparsescan.container import FrameFormatError, HEADER_BYTES, CRC_BYTES, pack_frame, unpack_frame
    from sparsescan.sampling.previous import PreviousFrame

    entry = SAMPLERS[name]
    record = entry.options_from({"ratio": 0.1})
    sender_previous = receiver_previous = None
    for i in range(4):
        scene = drive.range_scene(i)
        sent = entry.run(SimulatedLidar(scene), record, 0, sender_previous)
        data = pack_frame(sent, bits=8)
        # The receiver: the bytes, its own previous frame, the layout, this frame's pose and time.
        frame = unpack_frame(data, previous=receiver_previous, pose=scene.pose, timestamp=scene.timestamp)
        assert np.array_equal(np.sort(frame.indices), np.sort(sent.indices))
        assert frame.pattern_kind == "predicted"
        if i == 0:
            assert frame.pattern_bits > 0  # the first frame is k-NN's, its S_eta stored
        else:
            assert frame.pattern_bits == 0
            metadata = len(data) - HEADER_BYTES - CRC_BYTES - (frame.samples * 8 + 7) // 8
            assert 0 < metadata < 200  # the small header: sampler, ratio, options, the previous frame's CRC
        decoded = frame.to_acquisition()
        depth, _ = reconstruct(decoded, method="biharmonic")
        receiver_previous = PreviousFrame(depth=depth, unit_scale=scene.unit_scale, unit_offset=scene.unit_offset,
                                          geometry=scene.geometry, pose=scene.pose, timestamp=scene.timestamp,
                                          acquisition=decoded, index=i)
        # The sender plans from the same decoded reconstruction the receiver holds.
        sender_previous = dataclasses.replace(receiver_previous, acquisition=sent)
    with pytest.raises(FrameFormatError, match="previous="):
        unpack_frame(data)
    # A header may not ask the receiver for unbounded work (a round is a reconstruction).
    hostile = dict(sent.params, rounds=10**9) if name == "temporal" else dict(sent.params, seed=-1)
    with pytest.raises(ValueError, match="rounds must be|seed"):
        entry.replan(scene.shape, hostile, previous=receiver_previous, pose=scene.pose, timestamp=scene.timestamp)
    stale = dataclasses.replace(receiver_previous, depth=receiver_previous.depth * 0.5)
    with pytest.raises(FrameFormatError, match="not the one the sender planned from"):
        unpack_frame(data, previous=stale, pose=scene.pose, timestamp=scene.timestamp)
    # A frame planned by other rules (before plan_version, or a later one) is refused, not rebuilt.
    for older in ({key: value for key, value in sent.params.items() if key != "plan_version"},
                  dict(sent.params, plan_version=99)):
        with pytest.raises(ValueError, match="rules version"):
            entry.replan(scene.shape, older, previous=receiver_previous, pose=scene.pose, timestamp=scene.timestamp)


def test_the_temporal_memory_model_is_the_grids(frames, previous):
    """G = n xi N: the plan costs no bits (a fallback frame costs k-NN's S_eta on top)."""
    from sparsescan.budget import budget, memory_bits, memory_model_of
    from sparsescan.container import pack_frame, unpack_frame

    assert memory_model_of("temporal") == memory_model_of("temporal-knn") == "temporal"
    assert budget("temporal", chi=0.1).ratio == budget("grid", chi=0.1).ratio == pytest.approx(0.1)
    size = frames[1].depth.size
    assert memory_bits("temporal", 0.1, bits=8, size=size) == 8 * 0.1 * size
    planned = temporal(frames[1], previous)
    frame = unpack_frame(pack_frame(planned, bits=8), previous=previous, pose=frames[1].pose,
                         timestamp=frames[1].timestamp)
    assert frame.payload_bits == 8 * planned.samples == planned.memory_bits(8)
