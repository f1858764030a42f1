"""`sparsescan run` and `sparsescan reconstruct`, through click's CliRunner."""

import importlib.util
import json
import re

import imageio.v3 as iio
import numpy as np
import pytest
from click.testing import CliRunner

from sparsescan.acquisition import Acquisition
from sparsescan.commands.run import reconstruct_command, run
from sparsescan.completion import complete_heldout
from sparsescan.data import load_scene
from sparsescan.metrics import field_score, psnr, rmse
from sparsescan.reconstruct import reconstruct
from sparsescan.sampling import sample

SCENE = "synthetic/planes?seed=2&n_planes=4&shape=48x64"
HAS_ADMM = importlib.util.find_spec("sparsescan.reconstruct.admm") is not None
HAS_TWOSTAGE = importlib.util.find_spec("sparsescan.sampling.twostage") is not None


def invoke(command, args):
    result = CliRunner().invoke(command, args, catch_exceptions=False)
    return result


def run_json(*args):
    result = invoke(run, [SCENE, "--json", *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


@pytest.mark.parametrize("reconstructor", ["nearest", "linear", "cubic", "l1-tv2", "l1-tv2-diag"])
def test_run_json_matches_the_library(reconstructor):
    record = run_json("--sampler", "knn", "--ratio", "0.2", "--seed", "3", "--reconstructor", reconstructor)
    scene = load_scene(SCENE)
    acq = sample(scene, "knn", ratio=0.2, k=4, neighbourhood=None, alpha=0.5, draw="random", rng=3)
    depth, info = reconstruct(acq, method=reconstructor)
    assert record["psnr_db"] == pytest.approx(psnr(depth, scene.depth, mask=scene.valid), abs=1e-9)
    assert record["rmse"] == pytest.approx(rmse(depth, scene.depth, mask=scene.valid, scale=scene.unit_scale))
    assert record["iterations"] == info.iterations and record["objective"] == info.objective
    for key in [*acq.summary(), "reconstructor", "psnr_db", "rmse", "reconstruct_s", "iterations", "objective",
                "unknown_policy", "scene"]:
        assert key in record
    assert record["samples"] == acq.samples and record["reconstructor"] == reconstructor
    assert record["psnr_db"] > 20.0


def test_l1_tv2_beats_nearest_and_honours_max_iterations():
    nearest = run_json("--sampler", "grid", "--ratio", "0.15", "--reconstructor", "nearest")
    l1 = run_json("--sampler", "grid", "--ratio", "0.15", "--reconstructor", "l1-tv2", "--max-iterations", "7")
    assert l1["iterations"] == 7 and l1["converged"] is False
    assert l1["constraint_violation"] <= 1e-6
    full = run_json("--sampler", "grid", "--ratio", "0.15", "--reconstructor", "l1-tv2")
    assert full["psnr_db"] > nearest["psnr_db"] + 1.0
    assert full["objective"] < l1["objective"]


@pytest.mark.parametrize("sampler", ["grid", "random", "oracle", "knn"])
def test_every_sampler_runs(sampler):
    record = run_json("--sampler", sampler, "--ratio", "0.1", "--reconstructor", "linear")
    assert record["sampler"] == sampler and 0.05 < record["ratio_achieved"] < 0.15


@pytest.fixture()
def small_colour_scene(tmp_path, data_dir):
    """A 96x128 crop of Aloe (disparity + colour) as a scene folder: the full frame is slow to sample."""
    folder = tmp_path / "aloe_crop"
    folder.mkdir()
    for name in ("disp1.png", "view1.png"):
        image = iio.imread(data_dir / "middlebury" / "2006" / "Aloe" / name)
        iio.imwrite(folder / name, image[192:288, 272:400])
    return str(folder)


@pytest.mark.skipif(not HAS_TWOSTAGE, reason="two-stage sampler not written yet")
@pytest.mark.parametrize("sampler", ["twostage", "twostage-rgb"])
def test_two_stage_samplers_run(sampler, small_colour_scene):
    result = invoke(run, [small_colour_scene, "--sampler", sampler, "--ratio", "0.1", "--reconstructor", "linear",
                          "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["sampler"] == sampler and record["height"] == 96 and record["pilot_samples"] > 0


@pytest.mark.skipif(not HAS_ADMM, reason="ADMM solvers not written yet")
def test_run_admm_wtct():
    record = run_json("--sampler", "grid", "--ratio", "0.2", "--reconstructor", "admm-wtct",
                      "--max-iterations", "3")
    assert record["reconstructor"] == "admm-wtct" and record["iterations"] >= 1


def test_run_unknown_zero_and_figure(tmp_path, data_dir):
    figure = tmp_path / "run.png"
    result = invoke(run, ["middlebury/2005/Art", "--data-dir", str(data_dir), "--unknown", "zero",
                          "--sampler", "knn", "--ratio", "0.1", "--reconstructor", "linear", "-o", str(figure)])
    assert result.exit_code == 0, result.output
    assert "PSNR" in result.output and "unknown=zero" in result.output and "disparity_px" in result.output
    image = iio.imread(figure)
    assert image.shape[0] > 800 and image.shape[1] > 1000  # four panels, two by two (tests/test_figures.py)


def test_run_bad_options():
    result = CliRunner().invoke(run, [SCENE, "--ratio", "0.1", "--reconstructor", "linear",
                                      "--max-iterations", "5"])
    assert result.exit_code != 0 and "is not an option of reconstructor" in result.output
    result = CliRunner().invoke(run, [SCENE, "--ratio", "0.1", "--reconstructor", "bilinear"])
    assert result.exit_code != 0 and "bilinear" in result.output
    result = CliRunner().invoke(run, [SCENE, "--ratio", "1.5"])
    assert result.exit_code != 0 and "ratio" in result.output


# -- reconstruct SAMPLES.npz ----------------------------------------------------------------------
def write_samples(path, **arrays):
    np.savez(path, **arrays)
    return str(path)


def with_values(acq, values):
    return Acquisition(shape=acq.shape, indices=acq.indices, values=values, stages=(), sampler=acq.sampler,
                       ratio_target=acq.ratio_target)


@pytest.fixture()
def samples_file(tmp_path):
    scene = load_scene(SCENE)
    acq = sample(scene, "random", ratio=0.2, rng=5)
    values = acq.values.copy()
    values[:4] = np.nan  # no-returns are allowed and left out
    path = write_samples(tmp_path / "samples.npz", shape=np.array(acq.shape), indices=acq.indices, values=values,
                         sampler=np.str_("random"))
    return path, acq, values


def test_reconstruct_npy_matches_the_library(samples_file, tmp_path):
    path, acq, values = samples_file
    out = tmp_path / "depth.npy"
    result = invoke(reconstruct_command, [path, "--reconstructor", "l1-tv2", "-o", str(out), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    depth = np.load(out)
    expected, info = reconstruct(with_values(acq, values), method="l1-tv2")
    np.testing.assert_array_equal(depth, expected)
    assert record["no_returns"] == 4 and record["sampler"] == "random" and record["objective"] == info.objective


@pytest.mark.parametrize("bits, dtype", [("8", np.uint8), ("16", np.uint16)])
def test_reconstruct_png(samples_file, tmp_path, bits, dtype):
    path, acq, values = samples_file
    out = tmp_path / "depth.png"
    result = invoke(reconstruct_command, [path, "--reconstructor", "linear", "-o", str(out), "--png-bits", bits])
    assert result.exit_code == 0, result.output
    image = iio.imread(out)
    assert image.dtype == dtype and image.shape == acq.shape
    depth, _ = reconstruct(with_values(acq, values), method="linear")
    np.testing.assert_allclose(image / (2 ** int(bits) - 1), np.clip(depth, 0, 1), atol=0.5 / (2 ** int(bits) - 1) + 1e-12)


@pytest.mark.parametrize("arrays, message", [
    (dict(shape=np.array([48, 64]), indices=np.arange(5)), "missing array\\(s\\) values"),
    (dict(shape=np.array([48, 64]), indices=np.arange(5.0), values=np.zeros(5)), "'indices' must be a 1-D integer"),
    (dict(shape=np.array([48, 64]), indices=np.arange(5), values=np.zeros(5, dtype=np.int64)), "'values' must be a float"),
    (dict(shape=np.array([48, 64]), indices=np.arange(5), values=np.zeros(4)), "'values' must be a float"),
    (dict(shape=np.array([48.0, 64.0]), indices=np.arange(5), values=np.zeros(5)), "'shape' must be two positive"),
    (dict(shape=np.array([48, 64]), indices=np.array([0, 3072]), values=np.zeros(2)), "must lie in \\[0, 3072\\)"),
    (dict(shape=np.array([48, 64]), indices=np.array([1, 1]), values=np.zeros(2)), "repeats a pixel"),
    (dict(shape=np.array([48, 64]), indices=np.array([1, 2]), values=np.array([0.5, np.inf])), "inf"),
])
def test_reconstruct_rejects_bad_samples(tmp_path, arrays, message):
    path = write_samples(tmp_path / "bad.npz", **arrays)
    result = CliRunner().invoke(reconstruct_command, [path, "-o", str(tmp_path / "d.npy")])
    assert result.exit_code != 0
    assert re.search(message, result.output), result.output


def test_reconstruct_rejects_bad_files_and_outputs(tmp_path, samples_file):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    result = CliRunner().invoke(reconstruct_command, [str(junk), "-o", str(tmp_path / "d.npy")])
    assert result.exit_code != 0 and "not a readable .npz" in result.output
    result = CliRunner().invoke(reconstruct_command, [samples_file[0], "-o", str(tmp_path / "d.tiff")])
    assert result.exit_code != 0 and ".png or .npy" in result.output


def test_reconstruct_reads_what_unpack_writes(tmp_path):
    from sparsescan.commands.system import pack, unpack

    frame, samples, depth = tmp_path / "f.ssf", tmp_path / "f.npz", tmp_path / "d.npy"
    assert invoke(pack, [SCENE, "--ratio", "0.2", "--seed", "4", "-o", str(frame)]).exit_code == 0
    assert invoke(unpack, [str(frame), "-o", str(samples)]).exit_code == 0
    result = invoke(reconstruct_command, [str(samples), "--reconstructor", "linear", "-o", str(depth), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    scene = load_scene(SCENE)
    acq = sample(scene, "knn", ratio=0.2, k=4, neighbourhood=None, alpha=0.5, draw="random", rng=4)
    assert record["samples"] == acq.samples and record["sampler"] == "knn"
    # 8-bit quantised samples: the reconstruction is close to, not equal to, the float one.
    expected, _ = reconstruct(acq, method="linear")
    assert np.abs(np.load(depth) - expected).max() <= 1.0 / 255


def test_progress_bar_goes_to_stderr():
    result = CliRunner().invoke(run, [SCENE, "--ratio", "0.2", "--reconstructor", "l1-tv2", "--max-iterations", "30",
                                      "--progress", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["iterations"] == 30


# -- real scans: field metrics, held-out completion, points out ---------------------------------
KITTI_RANGE, KITTI_CAMERA = "kitti/000000/range", "kitti/000000/camera"


@pytest.fixture()
def kitti_data(data_dir):
    if not (data_dir / "kitti/object/training/velodyne/000000.bin").is_file():
        pytest.skip("the KITTI frame is not in the test data")
    return str(data_dir)


def test_run_on_a_scan_in_metres_reports_the_field_metrics(kitti_data):
    result = invoke(run, [KITTI_RANGE, "--data-dir", kitti_data, "--ratio", "0.2", "--reconstructor", "linear",
                          "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    scene = load_scene(KITTI_RANGE, data_dir=kitti_data)
    acq = sample(scene, "knn", ratio=0.2, rng=0)
    depth, _ = reconstruct(acq, method="linear")
    by_hand = field_score(depth, scene)
    for key in ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "delta1", "delta2", "delta3"):
        assert record[key] == pytest.approx(by_hand[key]), key
    assert record["rmse_mm"] == pytest.approx(1000 * record["rmse"])  # the same pixels, in mm
    assert record["field_pixels_scored"] == record["pixels_scored"] == scene.valid.sum()
    assert "return" in record["field_scored_on"]
    text = invoke(run, [KITTI_RANGE, "--data-dir", kitti_data, "--ratio", "0.2", "--reconstructor", "linear"]).output
    assert re.search(r"field metrics over \d+ pixels with a return .*RMSE \d+ mm.*iRMSE [\d.]+ 1/km.*delta<1.25\^3",
                     text), text
    assert "rmse_mm" not in run_json("--ratio", "0.2", "--reconstructor", "linear")  # not in metres: none


def test_run_heldout_completes_a_real_scan_and_scores_only_the_heldout_returns(kitti_data):
    result = invoke(run, [KITTI_CAMERA, "--data-dir", kitti_data, "--heldout", "0.2", "--seed", "3",
                          "--reconstructor", "linear", "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    expected = complete_heldout(load_scene(KITTI_CAMERA, data_dir=kitti_data), reconstructor="linear",
                                heldout_share=0.2, rng=3)
    for key in ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "delta1", "delta2", "delta3", "psnr_db",
                "input_returns", "heldout_returns"):
        assert record[key] == pytest.approx(expected[key]), key
    assert record["field_pixels_scored"] == record["heldout_returns"] == expected["heldout"].sum()
    assert record["seed"] == 3 and "held-out" in record["field_scored_on"]
    assert "depth" not in record and "heldout" not in record
    text = invoke(run, [KITTI_CAMERA, "--data-dir", kitti_data, "--heldout", "0.2", "--seed", "3",
                        "--reconstructor", "linear"]).output
    assert "depth completion from 80% of the scan's" in text and "held-out returns only" in text
    assert " mm, MAE " in text and "1/km" in text and "PSNR" in text
    other_seed = json.loads(invoke(run, [KITTI_CAMERA, "--data-dir", kitti_data, "--heldout", "0.2", "--seed", "4",
                                         "--reconstructor", "linear", "--json"]).output)
    assert other_seed["rmse_mm"] != record["rmse_mm"]  # the seed draws the held-out returns


@pytest.mark.parametrize("args, message", [
    (["--ratio", "0.1"], "takes no --ratio"),
    (["--sampler", "grid"], "takes no --sampler"),
    (["--k", "8"], "takes no sampler options"),
    (["--progress"], "takes no --progress"),
    (["--heldout", "1.5"], "heldout_share"),
])
def test_run_heldout_refuses_what_it_cannot_use(kitti_data, args, message):
    base = [KITTI_CAMERA, "--data-dir", kitti_data, "--reconstructor", "linear"]
    result = CliRunner().invoke(run, base + (args if "--heldout" in args else ["--heldout", "0.2", *args]))
    assert result.exit_code != 0 and message in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()[-1]) > 0


def test_run_heldout_needs_a_scene_in_metres(data_dir):
    result = CliRunner().invoke(run, ["middlebury/2005/Art", "--data-dir", str(data_dir), "--heldout", "0.2"])
    assert result.exit_code == 1 and "metres" in result.output and "disparity_px" in result.output


def _ply_vertices(path):
    from plyfile import PlyData

    return PlyData.read(str(path))["vertex"].data


def test_run_points_writes_the_reconstruction_in_the_sensor_frame(kitti_data, tmp_path):
    path = tmp_path / "scan.ply"
    result = invoke(run, [KITTI_RANGE, "--data-dir", kitti_data, "--ratio", "0.2", "--reconstructor", "linear",
                          "--points", str(path), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    scene = load_scene(KITTI_RANGE, data_dir=kitti_data)
    acq = sample(scene, "knn", ratio=0.2, rng=0)
    depth, _ = reconstruct(acq, method="linear")
    vertex = _ply_vertices(path)
    assert record["points_written"] == len(vertex) == np.count_nonzero(scene.to_original(depth) > 0)
    measured = vertex["measured"].astype(bool)
    assert record["points_measured"] == measured.sum() == np.count_nonzero(acq.mask & np.isfinite(acq.sparse_image()))
    # a measured point lies at its measured range from the sensor
    rows, cols = vertex["row"][measured], vertex["col"][measured]
    ranges = np.linalg.norm(np.stack([vertex["x"], vertex["y"], vertex["z"]], axis=1)[measured], axis=1)
    np.testing.assert_allclose(ranges, scene.to_original(scene.depth)[rows, cols], rtol=1e-5, atol=1e-4)


def test_run_heldout_points_mark_the_input_returns_and_the_figure_is_written(kitti_data, tmp_path):
    path, figure = tmp_path / "camera.ply", tmp_path / "camera.png"
    result = invoke(run, [KITTI_CAMERA, "--data-dir", kitti_data, "--heldout", "0.2", "--reconstructor", "linear",
                          "--points", str(path), "-o", str(figure), "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert (_ply_vertices(path)["measured"].sum() == record["points_measured"]
            == record["input_returns"] + record["hidden_returns"])  # hidden returns were measured, then dropped
    assert record["figure"] == str(figure) and iio.imread(figure).shape[1] > 1000


def test_points_are_refused_without_a_geometry(data_dir, tmp_path):
    result = CliRunner().invoke(run, ["middlebury/2005/Art", "--data-dir", str(data_dir), "--ratio", "0.1",
                                      "--points", str(tmp_path / "art.ply")])
    assert result.exit_code == 1 and "has no geometry" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "art.ply").exists()
    result = CliRunner().invoke(run, [SCENE, "--ratio", "0.1", "--points", str(tmp_path / "x.txt")])
    assert result.exit_code == 2 and ".ply" in result.output


def test_reconstruct_points_need_the_scene(kitti_data, tmp_path):
    scene = load_scene(KITTI_RANGE, data_dir=kitti_data)
    acq = sample(scene, "grid", ratio=0.2)
    samples = write_samples(tmp_path / "scan.npz", shape=np.array(acq.shape), indices=acq.indices, values=acq.values)
    out, points = tmp_path / "depth.npy", tmp_path / "scan.ply"
    result = CliRunner().invoke(reconstruct_command, [samples, "--reconstructor", "linear", "-o", str(out),
                                                      "--points", str(points)])
    assert result.exit_code == 2 and "--points needs --scene" in result.output
    result = invoke(reconstruct_command, [samples, "--reconstructor", "linear", "-o", str(out), "--points", str(points),
                                          "--scene", KITTI_RANGE, "--data-dir", kitti_data, "--json"])
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    vertex = _ply_vertices(points)
    assert record["points_written"] == len(vertex) == np.count_nonzero(scene.to_original(np.load(out)) > 0)
    assert vertex["measured"].sum() == np.count_nonzero(np.isfinite(acq.values))
    result = CliRunner().invoke(reconstruct_command, [samples, "-o", str(out), "--points", str(points),
                                                      "--scene", "synthetic/planes"])
    assert result.exit_code == 1 and ("has no geometry" in result.output)
    result = CliRunner().invoke(reconstruct_command, [samples, "-o", str(out), "--scene", "middlebury/2005/Art",
                                                      "--data-dir", kitti_data])
    assert result.exit_code == 1 and "65x502" in result.output and "370x463" in result.output


@pytest.mark.parametrize("unknown", ["mask", "zero"])
def test_experiment_trials_on_a_scan_carry_the_field_metrics(kitti_data, monkeypatch, unknown):
    from sparsescan.experiments.trial import run_trial

    monkeypatch.setenv("SPARSESCAN_DATA", kitti_data)
    config = {"scene": KITTI_RANGE, "unknown": unknown, "crop": None, "sampler": "knn", "ratio": 0.2,
              "sampler_params": {}, "bits": 8, "reconstructor": "linear", "reconstructor_options": {}}
    record = run_trial(config, 0)
    scene = load_scene(KITTI_RANGE, data_dir=kitti_data)
    depth, _ = reconstruct(sample(scene.with_unknown_policy(unknown), "knn", ratio=0.2, rng=0),
                           method="linear")
    by_hand = field_score(depth, scene)  # over the returns, whatever the unknown policy of the trial
    for key in ("rmse_mm", "mae_mm", "irmse_per_km", "imae_per_km", "delta1", "delta2", "delta3"):
        assert record[key] == pytest.approx(by_hand[key]), key
    assert record["field_pixels_scored"] == scene.valid.sum()
    config["scene"] = SCENE
    assert "rmse_mm" not in run_trial(config, 0)  # a scene not in metres gets none
