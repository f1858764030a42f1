"""`sparsescan pack`, `unpack` and `timing` as a user runs them."""

import click
import json

import numpy as np
from click.testing import CliRunner

from sparsescan.cli import main
from sparsescan.container import read_frame


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def test_the_system_commands_are_registered():
    assert {"pack", "unpack", "timing"} <= set(main.list_commands(click.Context(main)))


def test_pack_then_unpack_round_trip(tmp_path, data_dir):
    frame, samples = tmp_path / "aloe.ssf", tmp_path / "aloe.npz"
    result = run("pack", "middlebury/2006/Aloe", "--data-dir", data_dir, "--sampler", "knn", "--ratio",
                 "0.1", "--bits", "8", "-o", frame, "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["frame_bytes"] == frame.stat().st_size
    assert record["payload_bytes"] == -(-record["memory_bits"] // 8)
    assert record["memory_bits"] == 8 * record["samples"] + record["pattern_bits"]

    result = run("unpack", frame, "-o", samples, "--json")
    assert result.exit_code == 0, result.output
    info = json.loads(result.output)
    assert info["samples"] == record["samples"] and info["sampler"] == "knn"
    assert info["no_returns"] > 0  # Aloe has unknown pixels: they survive as no-echo codes
    with np.load(samples) as npz:
        decoded = read_frame(frame)
        assert np.array_equal(npz["indices"], decoded.indices)
        assert np.array_equal(npz["values"], decoded.values, equal_nan=True)
        assert np.array_equal(npz["rows"] * decoded.shape[1] + npz["cols"], decoded.indices)
        assert tuple(npz["shape"]) == (370, 427) and int(npz["bits"]) == 8
        assert npz["pattern_code"].size == record["pattern_bits"]
        assert json.loads(str(npz["params_json"]))["neighbourhood"] == "square"


def test_pack_text_output_on_the_builtin_scene(tmp_path):
    frame = tmp_path / "grid.ssf"
    result = run("pack", "--sampler", "grid", "--ratio", "0.1", "--bits", "12", "-o", frame)
    assert result.exit_code == 0, result.output
    assert "pattern bits" in result.output and read_frame(frame).bits == 12


def test_pack_bad_bits_and_unpack_corrupt_file_are_clear_errors(tmp_path):
    result = run("pack", "--sampler", "grid", "--ratio", "0.1", "--bits", "17", "-o", tmp_path / "x.ssf")
    assert result.exit_code == 2 and "[1, 16]" in result.output
    good = tmp_path / "good.ssf"
    assert run("pack", "--sampler", "random", "--ratio", "0.1", "-o", good).exit_code == 0
    broken = tmp_path / "broken.ssf"
    broken.write_bytes(good.read_bytes()[:-10])
    result = run("unpack", broken)
    assert result.exit_code == 1 and "CRC-32 mismatch" in result.output
    assert "Traceback" not in result.output
    alien = tmp_path / "alien.ssf"
    alien.write_bytes(b"GIF89a" + bytes(64))
    result = run("unpack", alien)
    assert result.exit_code == 1 and "bad magic" in result.output


def test_timing_json_reports_bounds_and_verdicts():
    result = run("timing", "--sampler", "grid", "--sampler", "knn", "--ratio", "0.1", "--fps", "30", "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["budget_s"] == 1 / 30
    names = [row["sampler"] for row in record["samplers"]]
    assert names == ["grid", "knn"]
    for row in record["samplers"]:
        assert row["lower_s"] <= row["upper_s"]
        assert row["verdict"] in ("fits", "fits only if pipelined", "does not fit")
        assert (row["verdict"] == "fits") == (row["upper_s"] <= record["budget_s"])
        assert row["max_fps_sequential"] == 1 / row["upper_s"]
        assert row["travel_deg"][0] > 0


def test_timing_table_and_orders():
    result = run("timing", "--sampler", "random", "--order", "stage-raster", "--fps", "1000")
    assert result.exit_code == 0, result.output
    assert "does not fit" in result.output and "random" in result.output
    result = run("timing", "--sampler", "grid", "--point-to-point", "--json")
    assert result.exit_code == 0 and json.loads(result.output)["scanner"]["fire_on_the_fly"] is False
    result = run("timing", "--fps", "0")
    assert result.exit_code == 2 and "--fps" in result.output


def test_unpacked_samples_feed_the_reconstruct_command(tmp_path):
    from sparsescan.commands.run import load_samples

    frame, samples = tmp_path / "f.ssf", tmp_path / "f.npz"
    assert run("pack", "--sampler", "knn", "--ratio", "0.2", "-o", frame).exit_code == 0
    assert run("unpack", frame, "-o", samples).exit_code == 0
    acq = load_samples(samples)
    decoded = read_frame(frame)
    assert acq.shape == decoded.shape and acq.sampler == "knn"
    assert np.array_equal(acq.indices, decoded.indices)


def test_timing_scanner_options():
    result = run("timing", "--sampler", "grid", "--fov", "30x20", "--settle-us", "50",
                 "--depth-range", "1,10", "--json")
    assert result.exit_code == 0, result.output
    scanner = json.loads(result.output)["scanner"]
    assert scanner["fov_deg"] == [30.0, 20.0] and scanner["depth_range_m"] == [1.0, 10.0]
    assert abs(scanner["settle_s"] - 5e-5) < 1e-15
    for bad in (["--fov", "wide"], ["--fov", "0x20"], ["--depth-range", "10,1"], ["--settle-us", "-1"]):
        result = run("timing", "--sampler", "grid", *bad)
        assert result.exit_code == 2 and "Traceback" not in result.output, result.output


def test_pack_and_unpack_outputs_are_checked_before_any_work(tmp_path):
    frame = tmp_path / "f.ssf"
    assert run("pack", "--ratio", "0.2", "-o", frame).exit_code == 0
    for argv, message in (
            (("pack", "--ratio", "0.2", "-o", tmp_path / "missing" / "f.ssf"), "does not exist"),
            (("pack", "--ratio", "0.2", "-o", tmp_path / "f.bin"), "must end in .ssf"),
            (("unpack", frame, "-o", tmp_path / "missing" / "s.npz"), "does not exist"),
            (("unpack", frame, "-o", tmp_path / "s.npy"), "must end in .npz")):
        result = run(*argv)
        assert result.exit_code != 0 and message in result.output, result.output
    assert sorted(path.name for path in tmp_path.iterdir()) == ["f.ssf"]


def test_unpack_of_a_frame_over_the_sample_limit_is_one_line(tmp_path):
    import struct
    import zlib

    from sparsescan.container import MAGIC, MAX_SAMPLES

    body = MAGIC + struct.pack(">HHIIBBHII", 1, 0, 8192, 8192, 1, 2, 0, MAX_SAMPLES + 1, 8192 * 8192)
    frame = tmp_path / "big.ssf"
    frame.write_bytes(body + struct.pack(">I", zlib.crc32(body)))
    result = run("unpack", frame)
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "truncated payload" in result.output or "more than a frame holds" in result.output


def test_timing_a_temporal_sampler_on_a_sequence(raw_drive_dir):
    """The temporal sampler timed on the drive's frame 1 with frame 0 brought forward: one sweep of
    exactly floor(xi N + 1/2) samples, and less mirror time than k-NN's two sweeps."""
    result = run("timing", raw_drive_dir, "--sampler", "knn", "--sampler", "temporal", "--ratio", "0.1", "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["sequence_frame"] == 1 and record["scene"].endswith("0000000001")
    knn, temporal = record["samplers"]
    assert temporal["fallback"] is None and knn["fallback"] is None
    assert temporal["samples"] == int(0.1 * 65 * 502 + 0.5)
    assert temporal["t_scan_s"] < knn["t_scan_s"]
    text = run("timing", raw_drive_dir, "--sampler", "temporal", "--ratio", "0.1")
    assert text.exit_code == 0 and "previous frame its frame 0" in text.output


def test_timing_a_temporal_sampler_needs_a_sequence(data_dir):
    result = run("timing", "middlebury/2006/Aloe", "--data-dir", data_dir, "--sampler", "temporal", "--ratio", "0.1")
    assert result.exit_code == 2 and "needs a sequence" in result.output and "SCENE" in result.output
    assert "Traceback" not in result.output


def test_timing_knn_streaming_on_a_still_scene(data_dir):
    """knn-streaming reads the previous frame only for its carried tau: on a still scene it is timed
    as it is, not refused as a temporal sampler is (the README's timing command names it)."""
    result = run("timing", "middlebury/2006/Aloe", "--data-dir", data_dir, "--sampler", "knn",
                 "--sampler", "knn-streaming", "--ratio", "0.1", "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["sequence_frame"] is None
    assert [row["sampler"] for row in record["samplers"]] == ["knn", "knn-streaming"]
    assert all(row["fallback"] is None for row in record["samplers"])
