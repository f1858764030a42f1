"""The report: file names built from a store cannot leave the output folder, every image keeps its
own row under a unique readable label, and an experiment that is no preset gets its own results
(gain over the grid, achieved ratio, times, field metrics), figures and no paper columns."""

from __future__ import annotations

import csv
import json
import re
import shutil
import sqlite3
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from sparsescan.commands.experiments import report as report_command
from sparsescan.experiments import (Budget, ExperimentSpec, ReconstructorSpec, ResultStore, SamplerSpec,
                                    SerialExecutor, preset_specs, run_experiment, write_report)
from sparsescan.experiments.cells import FIELD_METRIC_KEYS, cell_results
from sparsescan.experiments.report_csv import CELLS_CSV_HEADER
from sparsescan.experiments.report_paths import file_stems, image_labels, output_file, paper_image

SCENE = "synthetic/planes?seed=2&shape=40x56"
STEM = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9._-]*$")


def custom_spec(name="custom", scenes=(SCENE,), **changes) -> ExperimentSpec:
    fields = dict(name=name, scenes=tuple(scenes),
                  samplers=(SamplerSpec("grid", "Grid"), SamplerSpec("knn", "4-NN square", {"k": 4})),
                  budgets=(Budget("xi", 0.1), Budget("xi", 0.2)), reconstructors=(ReconstructorSpec("linear"),),
                  trials=2)
    fields.update(changes)
    return ExperimentSpec(**fields)


def files_under(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*")}


def rename_specs(store_path: Path, names) -> None:
    """Make a hostile store: the one spec it holds is stored again under each of ``names`` (what a
    store handed over by someone else may hold; the spec loader never sees these names)."""
    with sqlite3.connect(store_path) as db:
        name, spec, *rest = db.execute("SELECT name, spec, fingerprint, package_version, created_unix, updated_unix "
                                       "FROM specs").fetchone()
        db.execute("DELETE FROM specs")
        for index, hostile in enumerate(names):
            data = json.loads(spec)
            data["name"] = hostile
            db.execute("INSERT INTO specs VALUES (?, ?, ?, ?, ?, ?)",
                       (hostile, rest[0], json.dumps(data), rest[1], rest[2] + index, rest[3]))


# ------------------------------------------------------------------------------------ no escape from -o


# Names the spec itself accepts (at most 128 bytes, no control characters) but no file name may be.
HOSTILE_NAMES = ["../escaped", "../../etc/escaped", "/tmp/absolute", "..", ".hidden", "a/b", "a\\b", "CON",
                 "index", "README", "table4", "custom_cells", "x" * 128, "<b>bold</b>&amp;", "ü"]


def test_a_hostile_store_writes_only_inside_the_output_folder(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    store_path = work / "hostile.sqlite"
    run_experiment(custom_spec(), store_path, executor=SerialExecutor())
    rename_specs(store_path, HOSTILE_NAMES)
    out = work / "out"
    before = files_under(tmp_path)
    summary = write_report(store_path, out, figures=False)
    created = files_under(tmp_path) - before
    assert created and all(p.parent == out or p == out for p in created), sorted(map(str, created))
    assert not list(tmp_path.rglob("escaped*")) or all(p.parent == out for p in tmp_path.rglob("escaped*"))
    assert set(summary.specs) == set(HOSTILE_NAMES)
    # every spec its own files, nothing overwritten: one Markdown per spec, plus README.md
    markdown = {p.name for p in out.glob("*.md")} - {"README.md"}
    assert len(markdown) == len(HOSTILE_NAMES)
    assert all(STEM.match(Path(f).stem) for f in summary.files)
    page = (out / "index.html").read_text()
    assert "<b>bold</b>" not in page and "&lt;b&gt;bold&lt;/b&gt;&amp;amp;" in page


@pytest.mark.parametrize("name", ["x" * 300, "line\nbreak"])
def test_a_store_whose_spec_names_break_the_spec_limits_is_refused_and_nothing_is_written(tmp_path, name):
    work = tmp_path / "work"
    work.mkdir()
    store_path = work / "hostile.sqlite"
    run_experiment(custom_spec(), store_path, executor=SerialExecutor())
    rename_specs(store_path, [name])
    with pytest.raises(ValueError, match="name"):
        write_report(store_path, work / "out", figures=False)
    assert not (work / "out").exists() or not any((work / "out").iterdir())


@settings(max_examples=200, deadline=None)
@given(st.lists(st.text(min_size=0, max_size=120), min_size=1, max_size=8))
def test_file_stems_are_safe_distinct_and_stay_inside(tmp_path_factory, names):
    out = tmp_path_factory.mktemp("stems")
    stems = file_stems(names)
    assert set(stems) == set(names)
    lowered = [s.lower() for s in stems.values()]
    assert len(set(lowered)) == len(lowered)
    for name, stem in stems.items():
        assert STEM.match(stem) and len(stem) <= 89, stem
        assert stem.lower() not in {"index", "readme", "table4", "con", "nul"} and not stem.lower().endswith("_cells")
        assert stem == name or re.search(r"-[0-9a-f]{8}$", stem), (name, stem)  # a changed stem is marked
        for suffix in (".md", ".csv", "_cells.csv", "_zero_psnr.png"):
            assert output_file(out, stem + suffix).parent == out.resolve()


def test_plain_spec_names_keep_their_stem_and_others_are_marked():
    assert file_stems(["table3-quick", "my.spec_1", "fig11-quick-mask"]) == {
        "table3-quick": "table3-quick", "my.spec_1": "my.spec_1", "fig11-quick-mask": "fig11-quick-mask"}
    stems = file_stems(["../escaped", "escaped", "Escaped", "a/b", "a_b"])
    assert stems["escaped"] == "escaped" and re.fullmatch(r"escaped-[0-9a-f]{8}", stems["../escaped"])
    assert re.fullmatch(r"Escaped-[0-9a-f]{8}", stems["Escaped"])  # one folder may not tell case apart
    assert stems["a_b"] == "a_b" != stems["a/b"]


def test_output_file_refuses_paths_that_leave_the_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "outside.md").write_text("mine")
    (out / "planted.md").symlink_to(tmp_path / "outside.md")
    for name in ("../outside.md", "sub/x.md", "/etc/passwd", "planted.md"):
        with pytest.raises(ValueError, match="outside the output folder"):
            output_file(out, name)
    assert output_file(out, "fine.md") == out.resolve() / "fine.md"


def test_a_planted_link_in_the_output_folder_is_refused_one_line(tmp_path):
    store_path = tmp_path / "s.sqlite"
    run_experiment(custom_spec(), store_path, executor=SerialExecutor())
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (out / "custom.md").symlink_to(victim)
    result = CliRunner().invoke(report_command, [str(store_path), "-o", str(out), "--no-figures"])
    assert result.exit_code == 1
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "outside the output folder" in errors[0]
    assert victim.read_text() == "keep me"


# ------------------------------------------------------------------------------------ labels


def test_image_labels_are_unique_and_readable():
    labels = image_labels(["middlebury/2006/Aloe", "/d/middlebury/2005/Art/disp1.png",
                           "/d/middlebury/2006/Wood2/disp1.png", "/x/a/disp1.png", "/y/b/disp1.png",
                           "synthetic/planes?seed=2", "synthetic/planes?seed=3", "2006/aloe"])
    assert labels["/d/middlebury/2005/Art/disp1.png"] == "Art"  # a registered scene's file: its registry name
    assert labels["/d/middlebury/2006/Wood2/disp1.png"] == "Wood2"
    assert (labels["/x/a/disp1.png"], labels["/y/b/disp1.png"]) == ("a/disp1.png", "b/disp1.png")
    assert (labels["synthetic/planes?seed=2"], labels["synthetic/planes?seed=3"]) == ("planes?seed=2", "planes?seed=3")
    # the same scene written twice keeps what was written, so the two rows stay apart
    assert (labels["middlebury/2006/Aloe"], labels["2006/aloe"]) == ("middlebury/2006/Aloe", "2006/aloe")
    assert len(set(labels.values())) == len(labels)
    assert paper_image("/d/middlebury/2005/Art/disp1.png") == "Art" and paper_image("/x/a/disp1.png") is None
    assert paper_image("/d/middlebury/2005/Art/disp5.png") is None  # another view's disparity: not the paper's image


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.sampled_from(["a", "b", "c", "disp1.png", "x?s=1", "x?s=2"]), min_size=1, max_size=4)
                .map(lambda parts: "/".join(parts)), min_size=1, max_size=8))
def test_image_labels_never_merge_two_sources(sources):
    labels = image_labels(sources)
    assert set(labels) == set(sources)
    assert len(set(labels.values())) == len(labels)
    for source, label in labels.items():
        assert source == label or source.endswith("/" + label)


def test_two_images_of_one_file_name_keep_their_rows(tmp_path, data_dir):
    # Art and Wood2 given as paths (both disp1.png), in the registry's layout and copied elsewhere
    art, wood = (data_dir / "middlebury/2005/Art/disp1.png", data_dir / "middlebury/2006/Wood2/disp1.png")
    copies = []
    for folder, source in (("left", art), ("right", wood)):
        (tmp_path / folder).mkdir()
        copies.append(shutil.copy(source, tmp_path / folder / "disp1.png"))
    scenes = (str(art), str(wood), *map(str, copies))
    spec = custom_spec(scenes=scenes, crop=(40, 56), trials=1, unknown=("zero",))
    store_path = tmp_path / "paths.sqlite"
    run_experiment(spec, store_path, executor=SerialExecutor())
    write_report(store_path, tmp_path / "out", panels=False)
    with open(tmp_path / "out" / "custom.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == CELLS_CSV_HEADER
    assert {r["image"] for r in rows} == {"Art", "Wood2", "left/disp1.png", "right/disp1.png"}
    assert len(rows) == 4 * 2 * 2  # images x samplers x budgets: none dropped
    assert len({(r["image"], r["sampler"], r["budget_value"]) for r in rows}) == len(rows)
    assert {r["scene"] for r in rows} == set(scenes)
    # Art and its copy are the same pixels: the same numbers under two labels
    by = {(r["image"], r["sampler"], r["budget_value"]): r["psnr"] for r in rows}
    assert by[("Art", "Grid", "0.1")] == by[("left/disp1.png", "Grid", "0.1")] != by[("Wood2", "Grid", "0.1")]
    markdown = (tmp_path / "out" / "custom.md").read_text()
    assert all(f"| {label} |" in markdown for label in ("Art", "Wood2", "left/disp1.png", "right/disp1.png"))


def test_a_preset_over_paths_finds_the_paper_values(tmp_path, data_dir):
    base = preset_specs("table1", quick=True)[0]
    paths = (str(data_dir / "middlebury/2006/Aloe/disp1.png"), str(data_dir / "middlebury/2005/Art/disp1.png"))
    spec = ExperimentSpec(**{**{f: getattr(base, f) for f in base.__dataclass_fields__}, "scenes": paths,
                             "trials": 2})
    store_path = tmp_path / "p.sqlite"
    run_experiment(spec, store_path, executor=SerialExecutor())
    write_report(store_path, tmp_path / "out", figures=False)
    with open(tmp_path / "out" / f"{spec.name}.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    at_10 = {r["image"]: r for r in rows if r["column"] == "10%"}
    assert set(at_10) == {"Aloe", "Art", "Average"}
    assert float(at_10["Aloe"]["published"]) == 8.209 and at_10["Art"]["published"] != ""
    assert (tmp_path / "out" / "table4.md").exists()  # a store of presets carries the memory model's table
    assert "ours / paper (difference)" in (tmp_path / "out" / f"{spec.name}.md").read_text()
    with open(tmp_path / "out" / f"{spec.name}_cells.csv", newline="") as handle:
        cells = list(csv.DictReader(handle))
    assert len(cells) == 2 * 5 and all(float(c["t_pos_ms"]) > 0 and c["psnr"] == "" for c in cells)


@pytest.mark.parametrize("preset", ["fig8", "fig11"])
def test_pattern_panels_render_with_readable_titles(tmp_path, data_dir, preset):
    base = preset_specs(preset, quick=True, unknown="zero")[0]
    scenes = (str(data_dir / "middlebury/2006/Aloe/disp1.png"), "middlebury/2005/Art")
    spec = ExperimentSpec(**{**{f: getattr(base, f) for f in base.__dataclass_fields__}, "scenes": scenes,
                             "crop": (40, 56), "reconstructors": (ReconstructorSpec("linear"),),
                             "budgets": base.budgets[:2]})
    store_path = tmp_path / "p.sqlite"
    run_experiment(spec, store_path, executor=SerialExecutor())
    summary = write_report(store_path, tmp_path / "out")
    panel = tmp_path / "out" / f"{spec.name}_{'fig7' if preset == 'fig8' else 'fig10'}_panels.png"
    assert str(panel.resolve()) in summary.files and panel.stat().st_size > 5000


# ------------------------------------------------------------------------------------ custom experiments


def test_a_custom_experiment_gets_its_own_results_and_no_paper_columns(tmp_path):
    store_path = tmp_path / "c.sqlite"
    spec = custom_spec(unknown=("mask", "zero"))
    run_experiment(spec, store_path, executor=SerialExecutor())
    summary = write_report(store_path, tmp_path / "out", panels=False)
    out = tmp_path / "out"
    names = {Path(f).name for f in summary.files}
    assert names == {"custom.md", "custom.csv", "custom_mask_psnr.png", "custom_zero_psnr.png", "README.md",
                     "index.html"}
    assert not (out / "table4.md").exists()
    markdown = (out / "custom.md").read_text()
    assert "ours / paper" not in markdown and "no paper value exists" in markdown
    for heading in ("gain over grid (dB)", "achieved ratio", "t_pos (ms)", "sampling (ms)", "reconstruction (s)"):
        assert heading in markdown
    with open(out / "custom.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 2 * 2  # conventions x samplers x budgets
    with ResultStore(store_path, readonly=True) as store:
        stored = store.rows_for(spec)
    for row in rows:
        mine = [r for r in stored if r["unknown"] == row["unknown"] and r["sampler_label"] == row["sampler"]
                and r["budget_value"] == float(row["budget_value"])]
        assert int(row["trials"]) == len(mine) and float(row["psnr"]) == pytest.approx(
            sum(r["psnr"] for r in mine) / len(mine))
        if row["sampler"] == "4-NN square":
            grid = next(r for r in rows if r["unknown"] == row["unknown"] and r["sampler"] == "Grid"
                        and r["budget_value"] == row["budget_value"])
            assert float(row["gain_over_grid"]) == pytest.approx(float(row["psnr"]) - float(grid["psnr"]))
        else:
            assert row["gain_over_grid"] == ""
        assert float(row["ratio_achieved"]) == pytest.approx(sum(r["ratio_achieved"] for r in mine) / len(mine))
        assert float(row["t_pos_ms"]) > 0 and float(row["reconstruct_s"]) >= 0
    assert (out / "custom_mask_psnr.png").stat().st_size > 5000


def test_a_spec_that_claims_a_preset_it_does_not_fit_is_shown_as_plain_results(tmp_path):
    spec = custom_spec(name="liar", samplers=(SamplerSpec("grid", "Grid"),), metadata={"preset": "fig11"})
    store_path = tmp_path / "l.sqlite"
    run_experiment(spec, store_path, executor=SerialExecutor())
    write_report(store_path, tmp_path / "out", panels=False)
    markdown = (tmp_path / "out" / "liar.md").read_text()
    assert "names preset 'fig11' but its grid does not fit" in markdown and "results per cell" in markdown
    with open(tmp_path / "out" / "liar.csv", newline="") as handle:
        assert list(next(csv.reader(handle))) == CELLS_CSV_HEADER


def test_infeasible_and_missing_cells_are_shown_not_dropped(tmp_path):
    spec = custom_spec(samplers=(SamplerSpec("grid", "Grid"), SamplerSpec("oracle", "[12]")),
                       budgets=(Budget("chi", 0.10), Budget("chi", 0.25)), reconstructors=(ReconstructorSpec("none"),))
    cells = cell_results(spec, rows=[])
    assert len(cells) == 4 and all(c.trials == 0 for c in cells)
    infeasible = [c for c in cells if c.ratio is None]
    assert [(c.sampler, c.budget) for c in infeasible] == [("[12]", "chi=0.1")]  # its N-bit map alone is 12.5 %
    assert all(c.planned == 0 for c in infeasible) and all(c.planned == 1 for c in cells if c.sampler == "Grid")


@pytest.mark.parametrize("nested", [False, True], ids=["flat", "nested"])
def test_field_metrics_of_trials_are_shown(tmp_path, nested):
    spec = custom_spec(name="metric", trials=1)
    store_path = tmp_path / "m.sqlite"
    metrics = {"rmse_mm": 812.5, "mae_mm": 301.25, "irmse_per_km": 4.5, "imae_per_km": 2.25,
               "delta1": 0.91, "delta2": 0.97, "delta3": 0.99}
    assert set(metrics) == set(FIELD_METRIC_KEYS)
    with ResultStore(store_path) as store:
        store.register_spec(spec)
        for index, trial in enumerate(spec.expand()):
            values = {k: v + index for k, v in metrics.items()}
            record = {"psnr": 30.0 + index, "ratio_achieved": trial.config["ratio"], "samples": 10}
            record.update({"field_metrics": values} if nested else values)
            store.write_trial(spec.name, trial.config, trial.key, trial.seed, record)
    write_report(store_path, tmp_path / "out", panels=False)
    markdown = (tmp_path / "out" / "metric.md").read_text()
    assert "RMSE (mm)" in markdown and "δ<1.25" in markdown and "| 812.5 |" in markdown
    with open(tmp_path / "out" / "metric.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["rmse_mm"]) for r in rows] == [812.5 + i for i in range(len(rows))]
    assert "iRMSE (1/km)" in (tmp_path / "out" / "index.html").read_text()


def test_report_cli_says_where_it_wrote_and_keeps_errors_one_line(tmp_path):
    store_path = tmp_path / "s.sqlite"
    run_experiment(custom_spec(), store_path, executor=SerialExecutor())
    (tmp_path / "blocked").write_text("a file where the folder should be")
    result = CliRunner().invoke(report_command, [str(store_path), "-o", str(tmp_path / "blocked" / "out")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output.startswith("Error: cannot write the report") and len(result.output.splitlines()) == 1
    result = CliRunner().invoke(report_command, [str(store_path), "-o", str(tmp_path / "out"), "--no-figures"])
    assert result.exit_code == 0 and "wrote 4 files" in result.output
    assert (tmp_path / "out" / "index.html").exists()
