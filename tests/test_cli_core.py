"""`sparsescan sample` and `sparsescan budget` as a user runs them."""

import json

from click.testing import CliRunner

from sparsescan.cli import main

SAMPLE_KEYS = {"sampler", "neighbourhood", "ratio_target", "ratio_achieved", "samples", "pilot_samples",
               "refined_samples", "pattern_bits", "memory_bits", "t_pos_s"}


def run(*args):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_sample_json_on_the_builtin_scene():
    result = run("sample", "--sampler", "knn", "--ratio", "0.2", "--k", "4", "--neighbourhood", "diamond", "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert SAMPLE_KEYS <= record.keys()
    assert record["neighbourhood"] == "diamond" and record["ratio_target"] == 0.2
    assert record["samples"] == record["pilot_samples"] + record["refined_samples"]
    assert record["memory_bits"] == 8 * record["samples"] + record["pattern_bits"]


def test_sample_on_a_middlebury_scene_with_a_figure(data_dir, tmp_path):
    figure = tmp_path / "pattern.png"
    result = run("sample", "middlebury/2006/Aloe", "--data-dir", str(data_dir), "--sampler", "grid",
                 "--ratio", "0.1", "-o", str(figure), "--json")
    assert result.exit_code == 0, result.output
    record = json.loads(result.output)
    assert record["pattern_bits"] == 0 and abs(record["ratio_achieved"] - 0.1) < 0.005
    assert figure.stat().st_size > 10_000


def test_sample_bad_input_is_a_clear_error():
    result = CliRunner().invoke(main, ["sample", "--sampler", "knn", "--ratio", "1.5"])
    assert result.exit_code != 0 and "ratio must be in (0, 1)" in result.output
    result = CliRunner().invoke(main, ["sample", "--ratio", "0.2", "--alpha", "0.1"])
    assert result.exit_code != 0 and "smallest feasible alpha" in result.output
    result = CliRunner().invoke(main, ["sample", "no/such/scene", "--ratio", "0.2"])
    assert result.exit_code != 0 and "Traceback" not in result.output


def test_budget_prints_table_iv():
    result = run("budget", "--chi", "0.05,0.10,0.15,0.20,0.25", "--bits", "8")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert any(line.split()[-5:] == ["N/A", "N/A", "2.5%", "7.5%", "12.5%"] for line in lines)
    assert any(line.split()[-5:] == ["4.71%", "9.41%", "14.12%", "18.82%", "23.53%"] for line in lines)


def test_budget_json_and_bad_chi():
    record = json.loads(run("budget", "--chi", "0.25", "--size", "512x512", "--json").output)
    assert record["methods"]["twostage"][0]["ratio"] == 0.125
    result = CliRunner().invoke(main, ["budget", "--chi", "abc"])
    assert result.exit_code != 0 and "--chi" in result.output


def test_sample_knn_additive_places_the_extra_fraction_on_the_grid():
    record = json.loads(run("sample", "--sampler", "knn-additive", "--ratio", "0.1", "--extra-ratio", "0.05",
                            "--neighbourhood", "diamond", "--json").output)
    grid = json.loads(run("sample", "--sampler", "grid", "--ratio", "0.1", "--json").output)
    assert record["pilot_samples"] == grid["samples"]
    assert abs(record["refined_samples"] / (record["height"] * record["width"]) - 0.05) < 0.01
    missing = CliRunner().invoke(main, ["sample", "--sampler", "knn-additive", "--ratio", "0.1"])
    assert missing.exit_code != 0 and "--extra-ratio" in missing.output
    stray = CliRunner().invoke(main, ["sample", "--sampler", "knn", "--ratio", "0.2", "--extra-ratio", "0.1"])
    assert stray.exit_code != 0 and "--extra-ratio" in stray.output


def test_budget_refuses_an_empty_chi_list():
    for chi in ("", ",", " , "):
        result = CliRunner().invoke(main, ["budget", "--chi", chi])
        assert result.exit_code != 0 and "at least one compression ratio" in result.output


def test_budget_text_mode_prints_the_memory_for_size():
    result = run("budget", "--chi", "0.25", "--size", "512x512", "--sampler", "grid", "--sampler", "knn")
    assert result.exit_code == 0, result.output
    # Example 1: C = 0.25 * 8 * 512^2 = 524288 bits; grid at xi = chi fills it; k-NN at 23.53 % too.
    lines = result.output.splitlines()
    assert any(line.split() == ["capacity", "C", "524288"] for line in lines), result.output
    grid = next(line for line in lines[lines.index(next(l for l in lines if l.startswith("capacity"))):]
                if line.startswith("Uniform grid"))
    assert grid.split()[-1] == "524288"
    assert "512x512 = 262144 pixels" in result.output


def test_budget_without_size_prints_no_memory_table():
    result = run("budget", "--chi", "0.25")
    assert result.exit_code == 0 and "capacity C" not in result.output


def test_budget_size_with_160_digit_sides_is_a_clear_error():
    side = "9" * 160
    result = CliRunner().invoke(main, ["budget", "--size", f"{side}x{side}"])
    assert result.exit_code != 0 and "160-digit number" in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_budget_refuses_an_alpha_the_sampler_refuses():
    # One rule (eq. 29, sparsescan.budget.check_alpha): what budget affords, the sampler with the same k takes.
    result = CliRunner().invoke(main, ["budget", "--alpha", "0.1", "--k", "8"])
    assert result.exit_code != 0 and "smallest feasible alpha for k=8" in result.output
    for command in (["budget", "--alpha", "0.15", "--chi", "0.25"], ["sample", "--ratio", "0.2", "--alpha", "0.15"]):
        refused = CliRunner().invoke(main, command)
        assert refused.exit_code != 0 and "smallest feasible alpha for k=4 is 1/(1+k) = 0.2" in refused.output
    result = CliRunner().invoke(main, ["budget", "--alpha", "0.15", "--k", "8", "--chi", "0.25", "--json"])
    assert result.exit_code == 0 and '"k": 8' in result.output
    sampled = CliRunner().invoke(main, ["sample", "--ratio", "0.2", "--alpha", "0.15", "--k", "8", "--json"])
    assert sampled.exit_code == 0, sampled.output


def test_sample_output_is_checked_before_sampling(tmp_path):
    (tmp_path / "folder.png").mkdir()
    for target, message in ((tmp_path / "missing" / "p.png", "does not exist"),
                            (tmp_path / "p.bmpx", "must end in .png or .pdf or .svg"),
                            (tmp_path / "folder.png", "is a directory")):
        result = CliRunner().invoke(main, ["sample", "--ratio", "0.2", "-o", str(target)])
        assert result.exit_code != 0 and message in result.output, result.output
    assert sorted(path.name for path in tmp_path.iterdir()) == ["folder.png"]
    result = CliRunner().invoke(main, ["sample", "--ratio", "0.2", "-o", str(tmp_path / "p.pdf")])
    assert result.exit_code == 0 and (tmp_path / "p.pdf").stat().st_size > 1000
