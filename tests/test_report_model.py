"""The report as a model and renderers: the frozen model read from a store, the pattern panels
recomputed as a step of their own, and the presets' declarations (baseline, plots, panels) that
replace preset and sampler names tested by string."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sparsescan.experiments import (Budget, ExperimentSpec, ReconstructorSpec, ResultStore, SamplerSpec,
                                    SerialExecutor, SpecError, config_hash, preset_specs, run_experiment, write_report)
from sparsescan.experiments.cells import baseline_sampler, cell_results
from sparsescan.experiments.figures import draw_panels, panel_figures
from sparsescan.experiments.html_report import render_report
from sparsescan.experiments.pattern_panels import recompute_panels
from sparsescan.experiments.preset_report import PanelTrial, PatternPanels, PresetReport
from sparsescan.experiments.presets import ARITHMETIC, EXTRA_PRESETS, PRESET_REPORTS, PRESETS, declared_report
from sparsescan.experiments.report_markdown import spec_markdown
from sparsescan.experiments.report_model import PanelFigure, PanelTile, read_report

SCENES = ("synthetic/planes?seed=2&shape=40x56", "synthetic/planes?seed=3&shape=40x56")


def _from_preset(name: str, **changes) -> ExperimentSpec:
    base = preset_specs(name, quick=True, unknown="zero")[0]
    fields = {f: getattr(base, f) for f in base.__dataclass_fields__}
    fields.update({"scenes": SCENES, "crop": None, "reconstructors": (ReconstructorSpec("linear"),)}, **changes)
    return ExperimentSpec(**fields)


@pytest.fixture(scope="module")
def fig8_store(tmp_path_factory):
    """A fig8-shaped spec (its pilot grid and three patterns) on two small synthetic scenes."""
    spec = _from_preset("fig8", budgets=preset_specs("fig8", quick=True)[0].budgets[:1])
    path = tmp_path_factory.mktemp("model") / "fig8.sqlite"
    run_experiment(spec, path, executor=SerialExecutor())
    return path, spec


# ------------------------------------------------------------------------------------ declarations


@pytest.mark.parametrize("quick", [True, False])
@pytest.mark.parametrize("name", [p for p in PRESETS + EXTRA_PRESETS if p not in ARITHMETIC])
def test_every_preset_declares_a_report_whose_labels_are_its_samplers(name, quick):
    spec = preset_specs(name, quick=quick)[0]
    declared = declared_report(spec)
    assert declared is PRESET_REPORTS[name]
    labels = {s.label for s in spec.samplers}
    if declared.baseline is not None:
        # the paper's every gain is over its uniform grid: the declared baseline is that sampler
        assert declared.baseline in labels and baseline_sampler(spec).name == "grid"
    for panels in declared.panels:
        assert {t.sampler for t in panels.trials} <= labels, panels.figure


def test_every_preset_that_runs_has_a_declaration_and_no_other():
    assert set(PRESET_REPORTS) == set(PRESETS + EXTRA_PRESETS) - set(ARITHMETIC)


def test_the_baseline_is_the_declared_label_not_the_first_grid():
    samplers = (SamplerSpec("grid", "Coarse grid"), SamplerSpec("grid", "Grid"), SamplerSpec("knn", "k=4 square"))
    plain = ExperimentSpec(name="plain", scenes=SCENES[:1], samplers=samplers, budgets=(Budget("xi", 0.1),),
                           reconstructors=(ReconstructorSpec("linear"),))
    table3 = dataclasses.replace(plain, name="t3", metadata={"preset": "table3"})
    assert baseline_sampler(plain).label == "Coarse grid"  # a spec of no preset: its first uniform grid
    assert baseline_sampler(table3).label == "Grid"  # a preset: what it declares
    rows = [{"scene": SCENES[0], "unknown": "mask", "sampler_label": label, "budget_kind": "xi", "budget_value": 0.1,
             "reconstructor_label": "linear", "psnr": psnr} for label, psnr in
            (("Coarse grid", 20.0), ("Grid", 25.0), ("k=4 square", 27.5))]
    gains = {c.sampler: c.gain for c in cell_results(table3, rows)}
    assert gains == {"Coarse grid": -5.0, "Grid": None, "k=4 square": 2.5}
    assert {c.sampler: c.gain for c in cell_results(plain, rows)}["k=4 square"] == 7.5


def test_a_spec_declares_its_baseline_which_leaves_its_fingerprint_and_round_trips():
    samplers = (SamplerSpec("knn", "k=4 square"), SamplerSpec("grid", "Grid"), SamplerSpec("random", "Random"))
    plain = ExperimentSpec(name="plain", scenes=SCENES[:1], samplers=samplers, budgets=(Budget("xi", 0.1),),
                           reconstructors=(ReconstructorSpec("linear"),))
    assert plain.baseline == "Grid"  # by default its first uniform grid, wherever it is listed
    declared = dataclasses.replace(plain, baseline="Random")
    assert baseline_sampler(declared).label == "Random" and declared.fingerprint == plain.fingerprint
    assert ExperimentSpec.from_dict(declared.to_dict()).baseline == "Random"
    old = {key: value for key, value in declared.to_dict().items() if key != "baseline"}  # a store from before
    assert ExperimentSpec.from_dict(old).baseline == "Grid"
    rows = [{"scene": SCENES[0], "unknown": "mask", "sampler_label": label, "budget_kind": "xi", "budget_value": 0.1,
             "reconstructor_label": "linear", "psnr": psnr} for label, psnr in
            (("k=4 square", 27.5), ("Grid", 25.0), ("Random", 21.0))]
    assert {c.sampler: c.gain for c in cell_results(declared, rows)} == {"k=4 square": 6.5, "Grid": 4.0, "Random": None}
    no_grid = ExperimentSpec(name="n", scenes=SCENES[:1], samplers=samplers[::2], budgets=(Budget("xi", 0.1),),
                             reconstructors=(ReconstructorSpec("linear"),))
    assert no_grid.baseline is None and baseline_sampler(no_grid) is None
    with pytest.raises(SpecError, match="baseline must be the label of one of the spec's samplers"):
        dataclasses.replace(plain, baseline="grid")


@pytest.mark.parametrize("bad, match", [
    (lambda: PanelTrial("Grid", 1.5), "ratio"), (lambda: PanelTrial("", 0.2), "sampler"),
    (lambda: PatternPanels("f", "t", "sideways", (PanelTrial("Grid", 0.2),)), "arrangement"),
    (lambda: PatternPanels("f", "t", "by_image", ()), "trials"),
    (lambda: PatternPanels("f", "t", "by_image", (PanelTrial("Grid", 0.2),), count=0), "count"),
    (lambda: PresetReport(plots=("pie",)), "plots"),
    (lambda: PanelTile(np.zeros(3), "depth", "t"), "2-D"), (lambda: PanelTile(np.zeros((2, 2)), "x", "t"), "kind"),
])
def test_a_bad_declaration_is_refused_naming_the_field(bad, match):
    with pytest.raises(ValueError, match=match):
        bad()


# ------------------------------------------------------------------------------------ the model

PARTIAL = ExperimentSpec(name="partial", scenes=SCENES, unknown=("mask", "zero"), trials=3,
                         samplers=(SamplerSpec("grid", "Grid"), SamplerSpec("random", "Random")),
                         budgets=(Budget("xi", 0.1), Budget("xi", 0.2)), reconstructors=(ReconstructorSpec("linear"),))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kept=st.lists(st.booleans(), min_size=len(PARTIAL.expand()), max_size=len(PARTIAL.expand())),
       psnrs=st.lists(st.floats(0.0, 80.0), min_size=len(PARTIAL.expand()), max_size=len(PARTIAL.expand())))
def test_every_stored_trial_is_counted_once_in_the_model(tmp_path_factory, kept, psnrs):
    # a store holding any part of a spec's trials: the counts and means of the model are the store's
    path = tmp_path_factory.mktemp("partial") / "p.sqlite"
    trials = [t for t, keep in zip(PARTIAL.expand(), kept) if keep]
    written = {}
    with ResultStore(path) as store:
        store.register_spec(PARTIAL)
        for trial, psnr in zip(trials, psnrs):
            store.write_trial(PARTIAL.name, trial.config, trial.key, trial.seed,
                              {"psnr": psnr, "ratio_achieved": trial.config["ratio"], "samples": 1})
            written.setdefault(trial.key, []).append(psnr)
    (spec_report,) = read_report(path).specs
    assert spec_report.stored == len(trials) and spec_report.missing == len(PARTIAL.expand()) - len(trials)
    assert sum(c.trials for c in spec_report.cells) == len(trials)
    assert len(spec_report.cells) == len(PARTIAL.cells())  # one reconstructor: a result per cell, in order
    for cell, result in zip(PARTIAL.cells(), spec_report.cells):
        assert (result.scene, result.unknown, result.sampler, result.budget_value) == (
            cell.scene, cell.unknown, cell.sampler.label, cell.budget.value)
        mine = written.get(config_hash(PARTIAL.config_for(cell)), [])
        assert result.trials == len(mine)
        assert (result.psnr is None) == (not mine) and (not mine or result.psnr == pytest.approx(sum(mine) / len(mine)))



def test_the_model_is_frozen_and_counts_the_store(fig8_store):
    path, spec = fig8_store
    report = read_report(path)
    (spec_report,) = report.specs
    with ResultStore(path, readonly=True) as store:
        assert spec_report.stored == len(store.rows_for(spec)) == spec_report.planned > 0
    assert report.missing_trials == {spec.name: 0} and report.table4 is not None
    assert spec_report.preset and spec_report.baseline == "Grid 10%" and spec_report.panels == ()
    assert spec_report.declaration is PRESET_REPORTS["fig8"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec_report.stored = 0  # type: ignore[misc]
    assert isinstance(spec_report.tables, tuple) and isinstance(spec_report.cells, tuple)


def test_the_panels_are_recomputed_by_their_own_step_and_drawn_without_computing(fig8_store, tmp_path):
    path, spec = fig8_store
    messages: list[str] = []
    report = recompute_panels(read_report(path), progress=messages.append)
    (panels,) = report.specs[0].panels
    assert panels.figure == "fig7" and len(panels.tiles) == 2 and len(panels.tiles[0]) == len(spec.samplers)
    assert messages == [f"pattern panels of {spec.name} (recomputing a few trials)"]
    for pattern, reconstruction in zip(*panels.tiles):
        assert pattern.kind == "pattern" and reconstruction.kind == "depth"
        share = float(re.search(r"([0-9.]+)% sampled", pattern.title).group(1))
        assert share == pytest.approx(100 * pattern.values.mean(), abs=0.005)  # the title is the tile's own
        assert not pattern.values.flags.writeable
    again = recompute_panels(read_report(path)).specs[0].panels[0]
    assert all(np.array_equal(a.values, b.values) and a.title == b.title
               for row, other in zip(panels.tiles, again.tiles) for a, b in zip(row, other))
    files = panel_figures(tmp_path, report.specs[0])
    assert [p.rsplit("/", 1)[-1] for p in files] == [f"{report.specs[0].stem}_fig7_panels.png"]
    # the renderer draws any panels it is given; it has nothing to recompute
    tile = PanelTile(np.eye(8, dtype=bool), "pattern", "a diagonal")
    assert draw_panels(tmp_path / "drawn.png", PanelFigure("x", "handmade", ((tile, tile),))).endswith("drawn.png")
    assert (tmp_path / "drawn.png").stat().st_size > 1000


def test_panels_naming_a_sampler_the_spec_lacks_are_left_out_saying_so(tmp_path):
    spec = _from_preset("fig11", samplers=(SamplerSpec("grid", "Grid"), SamplerSpec("knn", "k=4", {"k": 4})),
                        budgets=(Budget("xi", 0.2),))
    path = tmp_path / "s.sqlite"
    run_experiment(spec, path, executor=SerialExecutor())
    messages: list[str] = []
    summary = write_report(path, tmp_path / "out", progress=messages.append)
    assert any("fig10 of" in m and "'4-NN square'" in m and "left out" in m for m in messages)
    assert not list((tmp_path / "out").glob("*_panels.png"))
    assert any(f.endswith("_zero_gain.png") for f in summary.files)  # the rest of the figures are there


def test_a_spec_shown_as_plain_results_gets_no_panels_even_where_it_names_a_preset(tmp_path):
    # it used to crash (IndexError in the figures module) when the panels were asked for
    spec = ExperimentSpec(name="liar", scenes=SCENES[:1], samplers=(SamplerSpec("grid", "Grid"),),
                          budgets=(Budget("xi", 0.1), Budget("xi", 0.2)), reconstructors=(ReconstructorSpec("linear"),),
                          metadata={"preset": "fig11"})
    path = tmp_path / "l.sqlite"
    run_experiment(spec, path, executor=SerialExecutor())
    summary = write_report(path, tmp_path / "out")
    assert not any(f.endswith("_panels.png") for f in summary.files)
    markdown = (tmp_path / "out" / "liar.md").read_text()
    assert "no sampler to compare with its baseline 'Grid'" in markdown and "results per cell" in markdown


def test_the_renderers_read_the_model_alone(fig8_store, tmp_path):
    path, spec = fig8_store
    report = read_report(path)
    write_report(path, tmp_path / "out", figures=False)
    stem = report.specs[0].stem
    assert (tmp_path / "out" / f"{stem}.md").read_text() == spec_markdown(report.specs[0])
    assert (tmp_path / "out" / "index.html").read_text() == render_report(report)


def test_average_rows_are_flagged_by_the_table_not_told_by_their_name():
    # an image of its own whose label starts with "Average" is one image, not the mean
    from sparsescan.experiments.html_report import comparison_table_html
    from sparsescan.experiments.paper_layout import comparison_tables

    spec = dataclasses.replace(preset_specs("table3", quick=True, unknown="zero")[0],
                               scenes=("/data/Average/disp1.png", "/data/Other/disp1.png"))
    (table,) = comparison_tables(spec, [])
    images = list(dict.fromkeys(image for image, _ in table.rows()))
    assert images == ["Average/disp1.png", "Other/disp1.png", "Average"]
    assert [table.is_summary(image) for image in images] == [False, False, True]
    assert comparison_table_html(table).count('<tr class="average">') == len(spec.samplers)
