"""The experiment harness: specs, store, runner, published values, report and CLI (fast, serial)."""

from __future__ import annotations

import csv
import itertools
import json
import sqlite3
from statistics import mean

import pytest
from click.testing import CliRunner

from sparsescan.commands.experiments import experiment, report, reproduce
from sparsescan.experiments import (Budget, ExperimentInterrupted, ExperimentSpec, ReconstructorSpec, ResultStore,
                                    SamplerSpec, SerialExecutor, SpecError, SpecMismatchError, StoreError,
                                    config_hash, load_spec, preset_specs, published_lookup, run_experiment,
                                    table4_comparison, write_report)
from sparsescan.experiments.presets import MIDDLEBURY_27, PRESETS, SIX_TESTBEDS
from sparsescan.experiments.published import published

SCENE = "synthetic/planes?seed=2&shape=40x56"
SUPPORT_TRIAL = "test_experiments_support:timed_trial"


def small_spec(**changes) -> ExperimentSpec:
    fields = dict(
        name="small", scenes=(SCENE,),
        samplers=(SamplerSpec("grid", "Grid"), SamplerSpec("knn", "4-NN square", {"k": 4, "neighbourhood": "square"})),
        budgets=(Budget("xi", 0.1), Budget("xi", 0.2)),
        reconstructors=(ReconstructorSpec("linear"),), trials=2, unknown=("mask", "zero"),
    )
    fields.update(changes)
    return ExperimentSpec(**fields)


def timed_spec(name="timed", *, trials=6, **params) -> ExperimentSpec:
    return ExperimentSpec(name=name, scenes=("any",), samplers=(SamplerSpec("knn", "k", params),),
                          budgets=(Budget("xi", 0.1),), reconstructors=(ReconstructorSpec("none"),),
                          trials=trials, trial=SUPPORT_TRIAL)


# ------------------------------------------------------------------------------------ spec


def test_expansion_covers_the_grid_and_runs_a_deterministic_sampler_once():
    spec = small_spec()
    trials = spec.expand()
    # grid: 2 budgets x 2 policies x 1 trial; knn: 2 x 2 x 2 trials
    assert len(trials) == 4 + 8
    keys = {(t.key, t.seed) for t in trials}
    assert len(keys) == len(trials)
    assert {t.config["unknown"] for t in trials} == {"mask", "zero"}


def test_config_hash_is_canonical_and_sensitive_to_every_input():
    config = small_spec().expand()[0].config
    shuffled = dict(reversed(list(config.items())))
    assert config_hash(shuffled) == config_hash(config)
    for key, value in (("ratio", 0.1000001), ("unknown", "zero"), ("reconstructor_options", {"tol": 1e-3})):
        assert config_hash(dict(config, **{key: value})) != config_hash(config)


def test_chi_budgets_go_through_the_memory_model_and_mark_infeasible_cells():
    spec = small_spec(budgets=(Budget("chi", 0.10), Budget("chi", 0.20)),
                      samplers=(SamplerSpec("grid"), SamplerSpec("oracle"), SamplerSpec("knn", params={"k": 4})))
    ratios = {(c.sampler.name, c.budget.value): c.ratio for c in spec.cells() if c.unknown == "mask"}
    assert ratios[("grid", 0.10)] == pytest.approx(0.10)
    assert ratios[("oracle", 0.10)] is None  # 10% cannot even hold the N-bit map (eq. 17)
    assert ratios[("oracle", 0.20)] == pytest.approx(0.075)
    assert ratios[("knn", 0.20)] == pytest.approx(0.20 * 8 / 8.5)
    assert not any(t.config["sampler"] == "oracle" and t.config["budget_value"] == 0.10 for t in spec.expand())


def test_fingerprint_ignores_prose_but_not_the_grid_and_survives_a_round_trip():
    spec = small_spec()
    assert small_spec(description="other words", notes=("n",)).fingerprint == spec.fingerprint
    assert small_spec(trials=3).fingerprint != spec.fingerprint
    again = ExperimentSpec.from_dict(json.loads(json.dumps(spec.to_dict())))
    assert again.fingerprint == spec.fingerprint
    assert [t.key for t in again.expand()] == [t.key for t in spec.expand()]


def test_toml_spec_loads_and_bad_specs_name_the_field(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text(f'''
name = "from-toml"
scenes = ["{SCENE}"]
trials = 2
unknown = ["mask"]
crop = [32, 48]
budgets = {{ chi = [0.15, 0.25] }}
[[samplers]]
name = "knn"
label = "4-NN diamond"
params = {{ k = 4, neighbourhood = "diamond" }}
[[samplers]]
name = "grid"
budgets = [{{ xi = 0.1 }}]
[[reconstructors]]
method = "linear"
''')
    spec = load_spec(good)
    assert spec.crop == (32, 48)
    assert [s.label for s in spec.samplers] == ["4-NN diamond", "grid"]
    assert len(spec.expand()) == 2 * 2 + 1

    cases = {
        'name = "x"\nscenes = ["a"]\nbudgets = {xi = [0.1]}\n[[reconstructors]]\nmethod = "linear"\n': "samplers",
        'name = "x"\nscenes = ["a"]\nbudgets = {xi = [1.5]}\n[[samplers]]\nname = "grid"\n'
        '[[reconstructors]]\nmethod = "linear"\n': "budget xi",
        'name = "x"\nscenes = ["a"]\ntrials = 0\nbudgets = {xi = [0.1]}\n[[samplers]]\nname = "grid"\n'
        '[[reconstructors]]\nmethod = "linear"\n': "trials",
        'name = "x"\nscenes = ["a"]\nbudgets = {xi = [0.1]}\ncolour = 1\n[[samplers]]\nname = "grid"\n'
        '[[reconstructors]]\nmethod = "linear"\n': "colour",
        'name = "x"\nscenes = ["a"]\nunknown = ["nan"]\nbudgets = {xi = [0.1]}\n[[samplers]]\nname = "grid"\n'
        '[[reconstructors]]\nmethod = "linear"\n': "unknown",
        'name = "x" scenes': "not valid TOML",
        'name = "x"\nscenes = ["a"]\nbudgets = {xi = [0.1]}\n[[samplers]]\nname = "gird"\n'
        '[[reconstructors]]\nmethod = "linear"\n': "name must be one of grid",
        'name = "x"\nscenes = ["a"]\nbudgets = {xi = [0.1]}\n[[samplers]]\nname = "grid"\n'
        '[[reconstructors]]\nmethod = "admm"\n': "method must be one of",
    }
    for index, (text, word) in enumerate(cases.items()):
        path = tmp_path / f"bad{index}.toml"
        path.write_text(text)
        with pytest.raises(SpecError, match=word):
            load_spec(path)


# ------------------------------------------------------------------------------------ store and runner


def test_serial_run_stores_every_input_and_result_and_a_rerun_skips_everything(tmp_path):
    store_path = tmp_path / "r.sqlite"
    spec = small_spec()
    events = []
    first = run_experiment(spec, store_path, executor=SerialExecutor(), progress=events.append)
    assert (first.completed, first.skipped, first.failed) == (12, 0, 0)
    assert events[0].done == 0 and events[-1].done == 12 and events[-1].total == 12
    with ResultStore(store_path) as store:
        rows = store.rows(spec_name="small")
        mode = store._db.execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"
    assert len(rows) == 12
    row = next(r for r in rows if r["sampler"] == "knn" and r["unknown"] == "zero")
    assert json.loads(row["config"])["sampler_params"] == {"k": 4, "neighbourhood": "square"}
    assert row["package_version"]
    assert 0.05 < row["ratio_achieved"] < 0.3
    assert row["memory_bits"] == row["samples"] * 8 + row["pattern_bits"]
    assert row["t_pos_s"] >= 0 and row["reconstruct_s"] >= 0 and row["iterations"] >= 1
    assert 10 < row["psnr"] < 80 and row["rmse"] > 0
    second = run_experiment(spec, store_path, executor=SerialExecutor())
    assert (second.completed, second.skipped) == (0, 12)


def test_a_changed_spec_of_the_same_name_is_refused_unless_allowed(tmp_path):
    store_path = tmp_path / "r.sqlite"
    run_experiment(timed_spec(trials=2), store_path, executor=SerialExecutor())
    with pytest.raises(SpecMismatchError, match="another grid"):
        run_experiment(timed_spec(trials=3), store_path, executor=SerialExecutor())
    summary = run_experiment(timed_spec(trials=3), store_path, executor=SerialExecutor(), allow_spec_change=True)
    assert (summary.skipped, summary.completed) == (2, 1)  # identical inputs reused, nothing mixed
    # Another name in the same store is another spec, with its own rows.
    other = run_experiment(timed_spec("other", trials=1, sleep_s=0.0), store_path, executor=SerialExecutor())
    assert other.completed == 1


def test_failing_trials_are_recorded_and_retried(tmp_path):
    store_path = tmp_path / "r.sqlite"
    spec = timed_spec(trials=4, fail_seeds=[2])
    summary = run_experiment(spec, store_path, executor=SerialExecutor())
    assert (summary.completed, summary.failed) == (3, 1)
    with ResultStore(store_path) as store:
        (failure,) = store.failures("timed")
        assert failure["seed"] == 2 and "configured to fail" in failure["error"]
    again = run_experiment(spec, store_path, executor=SerialExecutor())
    assert (again.skipped, again.failed) == (3, 1)


def test_keyboard_interrupt_stops_cleanly_and_keeps_finished_trials(tmp_path):
    store_path = tmp_path / "r.sqlite"
    spec = timed_spec(trials=10)

    def stop_after_three(event):
        if event.done == 3:
            raise KeyboardInterrupt

    with pytest.raises(ExperimentInterrupted) as caught:
        run_experiment(spec, store_path, executor=SerialExecutor(), progress=stop_after_three)
    assert caught.value.summary.completed == 3 and caught.value.summary.remaining == 7
    resumed = run_experiment(spec, store_path, executor=SerialExecutor())
    assert (resumed.skipped, resumed.completed) == (3, 7)


def test_corrupt_and_foreign_files_are_refused_with_a_clear_error(tmp_path):
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match="not a readable results store"):
        ResultStore(garbage)

    foreign = tmp_path / "foreign.sqlite"
    with sqlite3.connect(foreign) as db:
        db.execute("CREATE TABLE measurements (x REAL)")
    with pytest.raises(StoreError, match="not a sparsescan results store"):
        ResultStore(foreign)

    altered = tmp_path / "altered.sqlite"
    run_experiment(timed_spec(trials=1), altered, executor=SerialExecutor())
    with sqlite3.connect(altered) as db:
        db.execute("ALTER TABLE trials DROP COLUMN cpu_s")
    with pytest.raises(StoreError, match=r"missing \['cpu_s'\]"):
        ResultStore(altered)

    damaged = tmp_path / "damaged.sqlite"
    run_experiment(timed_spec(trials=30), damaged, executor=SerialExecutor())
    with sqlite3.connect(damaged) as db:  # fold the WAL in so the damage hits the main file
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(damaged.read_bytes())
    page = 4096
    data[2 * page:3 * page] = b"\xff" * page  # a page of the trials table
    damaged.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="damaged|not a readable"):
        with ResultStore(damaged) as store:
            store.rows()

    with pytest.raises(StoreError, match="does not exist"):
        ResultStore(tmp_path / "missing.sqlite", readonly=True)


# ------------------------------------------------------------------------------------ published values


def test_published_transcription_is_consistent_with_the_papers_own_averages():
    table3 = published_lookup("III")
    images = ("Aloe", "Art", "Baby2", "Dolls", "Moebius", "Rocks1")
    for method in ("Grid", "[13] w/ RGB", "[13]", "k=4 square", "k=4 diamond", "k=8"):
        for column in ("5%", "10%", "15%", "20%", "25%"):
            values = [table3[(i, method, column)].value for i in images]
            assert mean(values) == pytest.approx(table3[("Average", method, column)].value, abs=0.0075)
    table1 = published_lookup("I")
    for column in ("5%", "10%", "15%", "20%", "25%"):
        values = [table1[(i, "proposed", column)].value for i in images]
        assert mean(values) == pytest.approx(table1[("Average", "proposed", column)].value, abs=5e-4)
    assert published_lookup("VI")[("Rocks1", "[13]", "15%")].value == 27.34  # also quoted in Sec. V-B's text
    assert published_lookup("VI")[("Aloe", "[12]", "10%")].value is None  # N/A
    flagged = [v for v in published("III") if "INCONSISTENT" in v.note]
    assert {(v.image, v.method) for v in flagged} == {("Rocks1", "Grid"), ("Rocks1", "[13] w/ RGB"), ("Rocks1", "[13]")}
    assert [v.value for v in published("fig11") if v.image == "Average"] == [1.16, 1.50, 2.54, 3.79, 6.27]


def test_table4_is_reproduced_exactly_from_the_memory_model():
    table = table4_comparison()
    for comparison in table.comparisons:
        if comparison.published is None:
            assert comparison.ours is None
        else:
            assert comparison.ours == pytest.approx(comparison.published, abs=0.005)


def test_presets_cover_every_table_and_figure():
    assert set(PRESETS) == {"table1", "table2", "table3", "table4", "table5", "table6", "fig8", "fig11"}
    assert preset_specs("table4") == []
    quick = {s.metadata["preset"]: s for s in preset_specs("all", quick=True)}
    assert quick["table3"].unknown == ("zero", "mask") and quick["fig11"].unknown == ("zero", "mask")
    assert quick["table2"].unknown == ("zero",)
    assert len(MIDDLEBURY_27) == 27 and set(SIX_TESTBEDS) <= set(MIDDLEBURY_27)
    full = {s.metadata["preset"]: s for s in preset_specs("all")}
    assert full["table1"].trials == 100 and full["table2"].trials == 32
    assert full["table6"].budgets[0].kind == "chi" and full["table3"].budgets[0].kind == "xi"
    masked = preset_specs("fig11", unknown="mask", quick=True)[0]
    assert masked.unknown == ("mask",) and masked.name == "fig11-quick-mask"
    assert preset_specs("fig11", unknown=("zero", "mask"), quick=True)[0].name == "fig11-quick"
    with pytest.raises(ValueError, match="preset must be one of"):
        preset_specs("table7")


# ------------------------------------------------------------------------------------ report and CLI


def test_report_lays_out_ours_beside_the_paper(tmp_path, data_dir, monkeypatch):
    monkeypatch.setenv("SPARSESCAN_DATA", str(data_dir))
    base = preset_specs("fig11", quick=True)[0]
    spec = ExperimentSpec(**{**{f: getattr(base, f) for f in base.__dataclass_fields__},
                             "scenes": ("middlebury/2006/Aloe", "middlebury/2005/Art"), "crop": (48, 64),
                             "reconstructors": (ReconstructorSpec("linear", "L1-TV2"),), "unknown": ("mask",)})
    store_path = tmp_path / "r.sqlite"
    run_experiment(spec, store_path, executor=SerialExecutor())
    summary = write_report(store_path, tmp_path / "out", panels=False)
    assert summary.missing_trials == {spec.name: 0}
    with open(tmp_path / "out" / f"{spec.name}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    average = [r for r in rows if r["image"].startswith("Average") and r["column"] == "5%"]
    assert len(average) == 1 and float(average[0]["published"]) == 1.16
    assert float(average[0]["difference"]) == pytest.approx(float(average[0]["ours"]) - 1.16)
    per_image = [float(r["ours"]) for r in rows if r["image"] in ("Aloe", "Art") and r["method"] == "gain"
                 and r["column"] == "5%"]
    assert float(average[0]["ours"]) == pytest.approx(mean(per_image))
    markdown = (tmp_path / "out" / f"{spec.name}.md").read_text()
    assert "Unknown pixels: **mask**" in markdown and "| Aloe | gain |" in markdown
    assert (tmp_path / "out" / f"{spec.name}_mask_gain.png").stat().st_size > 1000
    assert (tmp_path / "out" / "table4.md").exists()


def test_cli_experiment_report_and_errors(tmp_path):
    spec_file = tmp_path / "demo.toml"
    spec_file.write_text(f'''
name = "cli-demo"
scenes = ["{SCENE}"]
trials = 2
budgets = {{ xi = [0.1, 0.2] }}
[[samplers]]
name = "knn"
params = {{ k = 4 }}
[[reconstructors]]
method = "nearest"
''')
    runner = CliRunner()
    result = runner.invoke(experiment, [str(spec_file), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    store_path = tmp_path / "demo.sqlite"
    assert "cli-demo: 4 run, 0 already stored, 0 failed" in result.output
    result = runner.invoke(experiment, [str(spec_file), "--jobs", "1"])
    assert "0 run, 4 already stored" in result.output

    result = runner.invoke(report, [str(store_path), "-o", str(tmp_path / "out"), "--no-figures"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "cli-demo.csv").exists()

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nscenes = ["a"]\nbudgets = {xi = [0.1]}\n')
    result = runner.invoke(experiment, [str(bad)])
    assert result.exit_code == 1 and "missing required field 'samplers'" in result.output

    corrupt = tmp_path / "corrupt.sqlite"
    corrupt.write_bytes(b"\x00garbage" * 512)
    result = runner.invoke(report, [str(corrupt), "-o", str(tmp_path / "o2")])
    assert result.exit_code == 1 and "not a readable results store" in result.output

    result = runner.invoke(reproduce, ["table4"])
    assert result.exit_code == 0 and "| all | This work | 4.71 / 4.71 (-0.00)" in result.output


def test_trial_honours_the_unknown_pixel_convention_and_the_centred_crop(data_dir, monkeypatch):
    import numpy as np

    from sparsescan.data import load_scene
    from sparsescan.experiments.trial import load_trial_scene, run_trial

    monkeypatch.setenv("SPARSESCAN_DATA", str(data_dir))
    spec = small_spec(scenes=("middlebury/2006/Flowerpots",), crop=(64, 96), trials=1,
                      samplers=(SamplerSpec("grid", "Grid"),), budgets=(Budget("xi", 0.2),))
    by_policy = {t.config["unknown"]: t for t in spec.expand()}
    scene = load_trial_scene(by_policy["mask"].config)
    full = load_scene("middlebury/2006/Flowerpots", data_dir=data_dir)
    row0, col0 = (full.shape[0] - 64) // 2, (full.shape[1] - 96) // 2
    expected = full.depth[row0:row0 + 64, col0:col0 + 96]
    assert np.array_equal(np.isnan(scene.depth), np.isnan(expected))
    assert np.allclose(scene.depth[scene.valid], expected[~np.isnan(expected)])
    masked = run_trial(by_policy["mask"].config, 0)
    zeroed = run_trial(by_policy["zero"].config, 0)
    assert masked["valid_fraction"] < 1.0 == zeroed["valid_fraction"]  # Flowerpots has unknown pixels here
    assert masked["samples"] == zeroed["samples"] and masked["psnr"] != zeroed["psnr"]


def test_cli_reproduces_table1_quick_end_to_end(tmp_path, data_dir):
    runner = CliRunner()
    store_path, out = tmp_path / "paper.sqlite", tmp_path / "report"
    result = runner.invoke(reproduce, ["table1", "--quick", "--jobs", "1", "--store", str(store_path),
                                       "--data-dir", str(data_dir), "--report", str(out)])
    assert result.exit_code == 0, result.output
    assert "table1-quick: 300 run, 0 already stored, 0 failed" in result.output
    with open(out / "table1-quick.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 7 * 5
    aloe = next(r for r in rows if r["image"] == "Aloe" and r["column"] == "10%")
    assert float(aloe["published"]) == 8.209 and 0 < float(aloe["ours"]) < 1000
    with ResultStore(store_path) as store:
        timed = store.rows(spec_name="table1-quick")
    assert len(timed) == 300 and all(r["t_pos_s"] > 0 and r["psnr"] is None for r in timed)
    assert {r["ratio"] for r in timed} == {0.05, 0.10, 0.15, 0.20, 0.25}


def test_the_documented_toml_example_is_a_valid_spec(tmp_path):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "experiments.md").read_text()
    block = text.split("```toml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "doc.toml"
    path.write_text(block)
    spec = load_spec(path)
    assert spec.name == "my-comparison" and spec.crop == (128, 128)
    # 2 scenes x 2 conventions x 2 budgets x (grid: 1 trial + 4-NN: 8 trials)
    assert len(spec.expand()) == 2 * 2 * 2 * (1 + 8)


def test_fig11_gains_average_the_trials_and_count_them():
    from sparsescan.experiments.report import fig11_gains

    spec = preset_specs("fig11", quick=True, unknown="zero")[0]
    scene, budget = spec.scenes[0], spec.budgets[0].value
    grid_label, knn_label = spec.samplers[0].label, spec.samplers[1].label
    rows = [{"unknown": "zero", "scene": scene, "sampler_label": grid_label, "budget_value": budget, "psnr": 30.0}]
    rows += [{"unknown": "zero", "scene": scene, "sampler_label": knn_label, "budget_value": budget, "psnr": p}
             for p in (31.0, 33.0)]
    gains = fig11_gains(spec, rows, "zero")
    grid, knn, gain, grid_trials, knn_trials = next(v for v in gains.values() if v[0] is not None)
    assert (grid, knn, gain, grid_trials, knn_trials) == (30.0, 32.0, 2.0, 1, 2)


# ------------------------------------------------------------------------------------ spec limits and types


def _toml_spec(tmp_path, body: str, name="limits"):
    path = tmp_path / f"{name}.toml"
    path.write_text(body)
    return path


_BASE_TOML = '''name = "x"
scenes = ["a"]
budgets = {xi = [0.1]}
[[samplers]]
name = "knn"
[[reconstructors]]
method = "linear"
'''


def test_a_huge_trial_count_is_refused_before_anything_is_expanded(tmp_path):
    import tracemalloc

    from sparsescan.experiments.spec_limits import MAX_EXPANDED_TRIALS, MAX_TRIALS

    path = _toml_spec(tmp_path, "trials = 1000000000000\n" + _BASE_TOML)
    tracemalloc.start()
    try:
        with pytest.raises(SpecError, match=f"trials must be at most {MAX_TRIALS}"):
            load_spec(path)
        # Within the per-cell limit but multiplied by the grid: refused by arithmetic too.
        with pytest.raises(SpecError, match=f"expands the grid of 20 cells to 20000000 trials; at most {MAX_EXPANDED_TRIALS}"):
            small_spec(trials=MAX_TRIALS, scenes=tuple(f"s{i}" for i in range(5)),
                       samplers=(SamplerSpec("knn", params={"k": 4}),))
        with pytest.raises(SpecError, match="cells"):
            small_spec(scenes=tuple(f"s{i}" for i in range(400)),
                       budgets=tuple(Budget("xi", (i + 1) / 1000) for i in range(200)))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 5_000_000
    at_limit = small_spec(trials=MAX_EXPANDED_TRIALS // 4, samplers=(SamplerSpec("knn", params={"k": 4}),))
    assert sum(1 for _ in itertools.islice(at_limit.iter_trials(), 1000)) == 1000  # lazily, on demand


@pytest.mark.parametrize("line, words", [
    ('trials = "8"', "trials must be an integer"),
    ('seed = 1.5', "seed must be an integer"),
    ('seed = 9223372036854775808', "seed must leave room"),
    ('bits = 99', "bits .* must be an integer in"),
    ('unknown = 3', "unknown must be a list; got int"),
    ('crop = 32', "crop must be a list; got int"),
    ('crop = "32x48"', "crop must be a list; got str"),
    ('notes = 5', "notes must be a list; got int"),
    ('description = ["a"]', "description must be a string; got list"),
    ('metadata = "m"', "metadata must be a table; got str"),
    ('trial = 5', "trial must name a function"),
    ('scenes = "synthetic/planes"', "scenes must be a list of scene sources; got the string 'synthetic/planes'"),
    ('scenes = 5', "scenes must be a non-empty list"),
    ('budgets = 0.1', "budgets must be a table such as"),
    ('budgets = {}', "budgets must hold at least one budget"),
    ('budgets = {xi = ["0.1"]}', "budget xi must be a real number"),
    ('budgets = {xi = 0.1, gamma = 1}', "keys must be among"),
    ('samplers = 3', "samplers must be a list of tables"),
    ('samplers = [{name = "knn", params = "k=4"}]', "sampler 'knn' params must be a table; got str 'k=4'"),
    ('samplers = [{name = "knn", label = 4}]', "sampler 'knn' label must be a non-empty string"),
    ('samplers = [{name = "knn", memory_model = 1}]', "memory_model must be a string; got int"),
    ('samplers = [{name = "knn", budgets = 0.1}]', "sampler 'knn' budgets must be a list"),
    ('samplers = [{name = "knn", params = {alpha = "half"}, budgets = [{chi = 0.2}]}]', "sampler 'knn': alpha must be a real"),
    ('samplers = [{name = 4}]', "sampler name must be a non-empty string"),
    ('reconstructors = [{method = "linear", options = [1]}]', "reconstructor 'linear' options must be a table; got list"),
    ('reconstructors = [{method = "linear", label = true}]', "label must be a non-empty string"),
    ('name = 7', "name must be a non-empty string"),
    ('name = "' + "n" * 129 + '"', "name must be at most 128 bytes"),
    ('name = "a\\nb"', "control characters"),
])
def test_fields_of_the_wrong_type_are_refused_naming_the_field(tmp_path, line, words):
    key = line.split("=", 1)[0].strip()
    kept = [row for row in _BASE_TOML.replace('[[samplers]]\nname = "knn"\n', "").replace(
        '[[reconstructors]]\nmethod = "linear"\n', "").splitlines() if not row.startswith(key + " ")]
    tables = {"samplers": '[[samplers]]\nname = "knn"\n', "reconstructors": '[[reconstructors]]\nmethod = "linear"\n'}
    tail = "".join(text for table, text in tables.items() if table != key)
    path = _toml_spec(tmp_path, line + "\n" + "\n".join(kept) + "\n" + tail)
    with pytest.raises(SpecError, match=words) as caught:
        load_spec(path)
    assert str(path) in str(caught.value)


def test_scenes_as_a_string_are_never_split_into_letters():
    with pytest.raises(SpecError, match="got the string"):
        small_spec(scenes="synthetic/planes")
    spec = small_spec(scenes=["synthetic/planes"])
    assert spec.scenes == ("synthetic/planes",)


def test_a_spec_file_larger_than_the_limit_is_refused_unread(tmp_path):
    from sparsescan.experiments.spec import MAX_SPEC_BYTES

    path = tmp_path / "big.toml"
    path.write_text(_BASE_TOML + "#" * MAX_SPEC_BYTES)
    with pytest.raises(SpecError, match="bytes, more than the"):
        load_spec(path)


def test_cli_refuses_hostile_specs_and_schedulers_in_one_line(tmp_path):
    import socket
    import threading

    runner = CliRunner()
    cases = {
        "trials = 1000000000000\n": "trials must be at most",
        'scenes = "synthetic/planes"\n': "got the string 'synthetic/planes'",
        "seed = 18446744073709551615\n": "seed must leave room",
        f'name = "{"n" * 300}"\n': "name must be at most 128 bytes",
    }
    top, tables = _BASE_TOML.split("[[", 1)
    for index, (line, words) in enumerate(cases.items()):
        key = line.split("=")[0].strip()
        kept = "".join(r for r in top.splitlines(keepends=True) if not r.startswith(key + " "))
        path = _toml_spec(tmp_path, line + kept + "[[" + tables, f"h{index}")
        result = runner.invoke(experiment, [str(path), "--jobs", "1"])
        assert result.exit_code == 1, result.output
        assert words in result.output and "Traceback" not in result.output
        assert len(result.output.strip().splitlines()) == 1, result.output
        assert not path.with_suffix(".sqlite").exists()  # refused before the store is touched

    server = socket.create_server(("127.0.0.1", 0))

    def answer_http():
        connection, _ = server.accept()
        with connection:
            connection.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")

    thread = threading.Thread(target=answer_http, daemon=True)
    thread.start()
    spec_file = _toml_spec(tmp_path, _BASE_TOML.replace('scenes = ["a"]', f'scenes = ["{SCENE}"]'), "dask")
    result = runner.invoke(experiment, [str(spec_file), "--scheduler", f"tcp://127.0.0.1:{server.getsockname()[1]}"])
    thread.join(10)
    server.close()
    assert result.exit_code == 1 and "does not answer like a Dask scheduler" in result.output, result.output
    assert "Traceback" not in result.output
