"""sparsescan stream and the moving synthetic scene it streams by default."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

from sparsescan.cli import main
from sparsescan.data import load_scene
from sparsescan.data.synthetic import moving_planes

SMALL = "synthetic/planes-moving?frames=4&seed=1&shape=48x64"


def _stream(*args):
    return CliRunner().invoke(main, ["stream", *args, "--no-bar"])


def test_moving_planes_moves_keeps_its_range_and_is_a_function_of_the_frame():
    first, later = moving_planes((48, 64), seed=2, frames=10, frame=0), moving_planes((48, 64), seed=2, frames=10,
                                                                                      frame=5)
    assert not np.array_equal(first.depth, later.depth)
    assert 0 <= later.depth.min() and later.depth.max() <= 1
    np.testing.assert_array_equal(later.depth, moving_planes((48, 64), seed=2, frames=10, frame=5).depth)
    # Occlusion edges: neighbouring pixels a whole depth band apart.
    assert np.abs(np.diff(later.depth, axis=1)).max() > 0.1
    resolved = load_scene("synthetic/planes-moving?frames=10&seed=2&frame=5&shape=48x64")
    np.testing.assert_array_equal(resolved.depth, later.depth)


@pytest.mark.parametrize(("options", "message"), [
    ({"frame": 3, "frames": 3}, "frame must be"),
    ({"frame": -1}, "frame must be"),
    ({"frames": 0}, "frames must be"),
    ({"n_planes": 0}, "n_planes must be"),
])
def test_moving_planes_refuses_bad_options(options, message):
    with pytest.raises(ValueError, match=message):
        moving_planes((16, 16), **options)


def test_json_lines_one_per_frame_then_a_summary():
    result = _stream(SMALL, "--sampler", "grid", "--ratio", "0.2", "--json")
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.output.splitlines()]
    frames, summary = lines[:-1], lines[-1]
    assert [record["frame"] for record in frames] == [0, 1, 2, 3]
    for record in frames:
        stages = sum(record[f"{stage}_s"] for stage in ("sample", "pack", "unpack", "reconstruct"))
        assert record["total_s"] == pytest.approx(stages)
        assert record["reconstructor"] == "biharmonic" and record["psnr_db"] > 15
    assert summary["kind"] == "summary" and summary["frames"] == 4
    assert summary["misses"] == sum(record["miss"] for record in frames)


def test_a_frame_over_budget_is_reported_as_a_miss():
    result = _stream(SMALL, "--sampler", "knn", "--ratio", "0.2", "--fps", "1e9", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.splitlines()[-1])
    assert summary["misses"] == 4 and summary["missed_frames"] == [0, 1, 2, 3]
    text = _stream(SMALL, "--sampler", "knn", "--ratio", "0.2", "--fps", "1e9")
    assert text.output.count("MISS") == 4 and "4 miss(es)" in text.output


def test_a_folder_is_streamed_in_name_order_and_the_plot_is_written(tmp_path):
    for k, name in enumerate(["b.npy", "a.npy", "c.npy"]):
        np.save(tmp_path / name, moving_planes((40, 50), seed=0, frames=3, frame=k).depth)
    (tmp_path / "notes.txt").write_text("not a frame")
    plot = tmp_path / "stream.png"
    result = _stream(str(tmp_path), "--sampler", "grid", "--ratio", "0.2", "--json", "-o", str(plot))
    assert result.exit_code == 0, result.output
    names = [json.loads(line)["scene"] for line in result.output.splitlines()[:-1]]
    assert [name.rsplit("/", 1)[-1].split(".")[0] for name in names] == ["a", "b", "c"]
    assert plot.stat().st_size > 0


@pytest.mark.parametrize(("source", "message"), [
    ("synthetic/planes-moving?frames=3&frame=1", "takes no frame= here: a sequence is streamed whole"),
    ("synthetic/planes-moving?frames=0", "frames must be an integer >= 1"),
    ("synthetic/planes-moving?frames=100001", r"frames must be in [1, 100000]"),
    ("synthetic/planes-moving?frames=x", "frames must be an integer"),
    ("no/such/folder", "neither a folder"),
])
def test_bad_sequences_are_one_line_errors(source, message):
    result = _stream(source, "--sampler", "grid", "--ratio", "0.2")
    assert result.exit_code != 0
    assert message in result.output and "Traceback" not in result.output


def test_points_of_a_scene_without_geometry_is_a_one_line_error(tmp_path):
    result = _stream(SMALL, "--sampler", "grid", "--ratio", "0.2", "--points", str(tmp_path / "p.ply"))
    assert result.exit_code != 0 and "--points" in result.output and "geometry" in result.output


def test_a_folder_of_point_clouds_streams_and_writes_the_last_frame_as_points(tmp_path):
    import os
    from pathlib import Path
    cloud = Path(os.environ.get("SPARSESCAN_DATA", "")) / "kitti" / "object" / "training" / "velodyne" / "000000.bin"
    if not cloud.is_file():
        pytest.skip("the KITTI frame is not in $SPARSESCAN_DATA")
    (tmp_path / "000000.bin").symlink_to(cloud)
    ply = tmp_path / "last.ply"
    result = _stream(str(tmp_path), "--sampler", "knn", "--ratio", "0.2", "--json", "--points", str(ply))
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.splitlines()[-1])
    assert summary["frames"] == 1 and summary["points"] > 0
    assert ply.read_bytes().startswith(b"ply")


@pytest.mark.parametrize("options, message", [
    (["--ratio", "1.5"], r"ratio must be in \(0, 1\); got 1.5"),
    (["--ratio", "0.1", "--alpha", "0.05"], "alpha=0.05 with k=4 needs eta"),
])
def test_a_bad_sampler_option_is_one_error_line_before_any_frame_or_progress_bar(options, message):
    result = CliRunner().invoke(main, ["stream", *options])
    assert result.exit_code == 1
    assert re.search(message, result.stderr) and "stream:" not in result.stderr and "Traceback" not in result.stderr
