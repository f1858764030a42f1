"""The frame loop as a library (sparsescan.pipeline): run_frame, stream, summarise."""

from __future__ import annotations

import contextlib
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sparsescan import reconstruct, sample
from sparsescan.container import pack_frame, unpack_frame
from sparsescan.data import load_scene, parse_source
from sparsescan.metrics import score
from sparsescan.pipeline import STAGES, FrameError, FrameResult, run_frame, stream, summarise
from sparsescan.sampling.grid import GridOptions
from sparsescan.sampling.previous import PreviousFrame
from sparsescan.sampling.registry import SAMPLERS, Sampler, register

SEQUENCE = "synthetic/planes-moving?frames=3&seed=1&shape=48x64"


@pytest.fixture(scope="module")
def scene():
    return load_scene("synthetic/planes?shape=48x64&seed=2")


def test_run_frame_is_the_library_steps_in_order_each_timed(scene):
    result = run_frame(scene, "grid", "biharmonic", sampler_options={"ratio": 0.2})
    assert isinstance(result, FrameResult) and result.stages == STAGES
    assert result.total_s == pytest.approx(sum(result.latency.values()))
    assert result.fps == pytest.approx(1 / result.total_s)
    by_hand = sample(scene, "grid", ratio=0.2)
    packed = pack_frame(by_hand, bits=8)
    decoded = unpack_frame(packed).to_acquisition()
    depth, _ = reconstruct(decoded, method="biharmonic")
    np.testing.assert_array_equal(result.acquisition.indices, by_hand.indices)
    np.testing.assert_array_equal(result.decoded.values, decoded.values)
    np.testing.assert_array_equal(result.depth, depth)
    assert result.frame_bytes == len(packed)
    assert result.scores == score(depth, scene) and result.field == {}  # a normalised scene: no field metrics
    np.testing.assert_array_equal(result.measured, decoded.mask & np.isfinite(decoded.sparse_image()))
    record = result.record()
    assert record["frame"] == 0 and record["samples"] == by_hand.samples
    assert record["psnr_db"] == result.scores["psnr_db"]


def test_without_the_container_the_reconstruction_is_from_the_acquisition_as_measured(scene):
    result = run_frame(scene, "random", "nearest", sampler_options={"ratio": 0.1}, rng=3, bits=None, scored=False)
    assert result.stages == ("sample", "reconstruct") and result.frame_bytes is None
    assert result.decoded is result.acquisition and result.scores == {} and "psnr_db" not in result.record()
    depth, _ = reconstruct(sample(scene, "random", ratio=0.1, rng=3), method="nearest")
    np.testing.assert_array_equal(result.depth, depth)


def test_field_metrics_for_a_scene_in_metres(scene):
    metres = dataclasses.replace(scene, unit="m", unit_scale=80.0)
    result = run_frame(metres, "grid", "nearest", sampler_options={"ratio": 0.2}, bits=None)
    assert result.field["field_pixels_scored"] == metres.valid.sum() and result.field["rmse_mm"] >= 0
    assert run_frame(metres, "grid", "nearest", sampler_options={"ratio": 0.2}, field_metrics=False).field == {}


@contextlib.contextmanager
def registered(entry):
    """``entry`` in the sampler registry for the block (an Acquisition is named after its entry)."""
    register(entry)
    try:
        yield entry
    finally:
        del SAMPLERS[entry.name]


def _recording_sampler(seen: list):
    """A temporal sampler (not registered) that keeps what the loop handed it and samples the grid."""
    def function(lidar, record, rng, previous):
        seen.append(previous)
        return SAMPLERS["grid"].function(lidar, record, rng)

    return Sampler("grid-recording", function, GridOptions, "none", "grid", False, help="test",
                   layout=SAMPLERS["grid"].layout, uses_previous=True)


def test_stream_hands_each_frame_the_previous_decoded_reconstruction_pose_and_time():
    moving = parse_source(SEQUENCE)
    frames = []
    for index, frame in enumerate(moving.frames()):
        pose = np.eye(4)
        pose[0, 3] = 0.5 * index  # the sensor moves 0.5 m along x per frame
        frames.append(dataclasses.replace(frame, pose=pose, timestamp=0.1 * index))
    seen: list = []
    with registered(_recording_sampler(seen)) as entry:  # its frames are packed: the container reads its entry
        results = list(stream(frames, entry, "biharmonic", sampler_options={"ratio": 0.2}))
    assert [result.index for result in results] == [0, 1, 2] and seen[0] is None
    for result, handed in zip(results[:-1], seen[1:], strict=True):
        assert isinstance(handed, PreviousFrame) and handed.index == result.index
        np.testing.assert_array_equal(handed.depth, result.depth)  # the decoded reconstruction, never the truth
        assert not handed.depth.flags.writeable
        np.testing.assert_array_equal(handed.pose, frames[result.index].pose)
        assert handed.timestamp == pytest.approx(0.1 * result.index) and handed.acquisition is result.acquisition
        assert handed.unit_scale == frames[result.index].unit_scale and handed.geometry is None


def test_a_sampler_that_uses_no_previous_frame_samples_as_alone():
    frames = list(parse_source(SEQUENCE).frames())
    looped = [r.acquisition for r in stream(frames, "knn", sampler_options={"ratio": 0.2}, rng=4)]
    for frame, acquisition in zip(frames, looped, strict=True):
        np.testing.assert_array_equal(acquisition.indices, sample(frame, "knn", ratio=0.2, rng=4).indices)


def test_an_int_seed_repeats_the_draws_a_generator_goes_on():
    still = [load_scene("synthetic/planes?shape=32x32")] * 2
    same = [r.acquisition.indices for r in stream(still, "random", "nearest", sampler_options={"ratio": 0.2}, rng=7)]
    np.testing.assert_array_equal(same[0], same[1])
    drawn = [r.acquisition.indices for r in stream(still, "random", "nearest", sampler_options={"ratio": 0.2},
                                                   rng=np.random.default_rng(7))]
    assert not np.array_equal(drawn[0], drawn[1])


def test_bad_options_are_refused_before_any_frame_is_read():
    read = []

    def frames():
        read.append(1)
        yield load_scene("synthetic/planes?shape=16x16")

    for kwargs, message in [({"sampler_options": {"ratio": 1.5}}, r"ratio must be in \(0, 1\)"),
                            ({"sampler_options": {"ratio": 0.2, "k": 4}}, "does not take k"),
                            ({"reconstructor_options": {"max_iterations": 3}}, "max_iterations"),
                            ({"bits": 17}, r"bits must be an integer in \[1, 16\]"),
                            ({"field_metrics": "yes"}, "field_metrics"),
                            ({"scored": 1}, "scored must be True or False")]:
        options = {"sampler_options": {"ratio": 0.2}, **kwargs}
        with pytest.raises((ValueError, TypeError), match=message):
            stream(frames(), "grid", "nearest", **options)
    with pytest.raises(ValueError, match="sampler must be one of"):
        stream(frames(), "no-such-sampler")
    with pytest.raises(TypeError, match="frames must be an iterable of Scene"):
        stream(load_scene("synthetic/planes?shape=16x16"), "grid", sampler_options={"ratio": 0.2})
    assert read == []
    with pytest.raises(TypeError, match="frame 0 must be a sparsescan.Scene"):
        next(stream(["not a scene"], "grid", sampler_options={"ratio": 0.2}))
    with pytest.raises(TypeError, match="scene must be a sparsescan.Scene"):
        run_frame(np.zeros((4, 4)), "grid", sampler_options={"ratio": 0.2})
    scene = load_scene("synthetic/planes?shape=16x16")
    with pytest.raises(ValueError, match="index must be an integer >= 0"):
        run_frame(scene, "grid", sampler_options={"ratio": 0.2}, index=-1)
    with pytest.raises(TypeError, match="previous must be a PreviousFrame"):
        run_frame(scene, "grid", sampler_options={"ratio": 0.2}, previous=scene)
    with pytest.raises(TypeError, match="sampler_options must be a mapping"):
        run_frame(scene, "grid", sampler_options=[("ratio", 0.2)])


def test_each_method_is_checked_once_per_stream_and_its_entry_run_per_frame(monkeypatch):
    from sparsescan.reconstruct.reconstructor import Reconstructor
    from sparsescan.reconstruct.registry import RECONSTRUCTORS

    checked, runs = [], []
    checked_options, run_entry = Reconstructor.options_from, Reconstructor.run
    monkeypatch.setattr(Reconstructor, "options_from", lambda self, options: checked.append(self.name)
                        or checked_options(self, options))
    monkeypatch.setattr(Reconstructor, "run", lambda self, *args: runs.append(self.name) or run_entry(self, *args))
    frames = parse_source("synthetic/planes-moving?frames=3&shape=24x32")
    by_name = [r.depth for r in stream(frames.frames(), "grid", "linear", sampler_options={"ratio": 0.2})]
    assert checked == ["linear"] and runs == ["linear"] * 3
    by_entry = [r.depth for r in stream(frames.frames(), SAMPLERS["grid"], RECONSTRUCTORS["linear"],
                                        sampler_options={"ratio": 0.2})]
    assert all(np.array_equal(a, b) for a, b in zip(by_name, by_entry, strict=True))


def test_a_failing_stage_is_a_frame_error_naming_the_stage_and_frame(scene):
    def broken(lidar, record, rng, previous):
        if previous is not None:
            raise ValueError("the scanner jammed")
        return SAMPLERS["grid"].function(lidar, record, rng)

    entry = Sampler("grid-broken", broken, GridOptions, "none", "grid", False, help="test",
                    layout=SAMPLERS["grid"].layout, uses_previous=True)
    with registered(entry):
        results = stream([scene, scene], entry, "nearest", sampler_options={"ratio": 0.2})
        assert next(results).index == 0
        with pytest.raises(FrameError, match="the scanner jammed") as info:
            next(results)
    assert info.value.stage == "sample" and info.value.index == 1 and isinstance(info.value, ValueError)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 0.1), min_size=1, max_size=30), st.floats(5.0, 200.0))
def test_summary_counts_each_miss_and_the_achieved_rate(totals, fps):
    records = [{"frame": k, "total_s": t, "sample_s": t, "psnr_db": 30.0} for k, t in enumerate(totals)]
    summary = summarise(records, fps=fps)
    assert summary["misses"] == sum(t > 1 / fps for t in totals) == len(summary["missed_frames"])
    assert summary["frames"] == len(totals) and summary["mean_psnr_db"] == pytest.approx(30.0)
    elapsed = sum(totals)
    assert summary["achieved_fps"] == (math.inf if elapsed <= 0 else pytest.approx(len(totals) / elapsed))
    assert "median_pack_s" not in summary  # only the stages the frames ran


def test_summary_refuses_what_it_cannot_summarise():
    with pytest.raises(ValueError, match="fps must be a positive number"):
        summarise([{"frame": 0, "total_s": 0.1}], fps=0)
    with pytest.raises(ValueError, match="at least one frame"):
        summarise([], fps=30)


def test_the_loop_needs_no_command_line_package():
    """The library's loop raises library errors and imports none of the CLI's packages."""
    import subprocess
    import sys

    blocked = ", ".join(repr(name) for name in ("click", "tqdm", "matplotlib"))
    code = (f"import sys\nfor name in ({blocked},):\n    sys.modules[name] = None\n"
            "import sparsescan\nfrom sparsescan.data import parse_sequence\n"
            f"frames = parse_sequence({SEQUENCE!r}).frames()\n"
            "results = list(sparsescan.pipeline.stream(frames, 'knn', sampler_options={'ratio': 0.2}, rng=0))\n"
            "assert [r.index for r in results] == [0, 1, 2]\n"
            "try:\n    sparsescan.pipeline.run_frame(results[0].scene, 'knn', sampler_options={'ratio': 2})\n"
            "except ValueError as exc:\n    print(type(exc).__name__, exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "ratio must be in (0, 1)" in out
