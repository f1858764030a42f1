"""The paper's tables (I, II, III, IV, V, VI) and figures (8, 11) laid out from a preset's store rows,
each cell beside the published value."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from statistics import mean

from .cells import Row, baseline_sampler, group_rows, mean_of_present
from .comparison import Comparison, ComparisonTable
from .presets import declared_report
from .published import column_label, published_lookup
from .report_paths import file_stems, image_labels, paper_image
from .spec import ExperimentSpec


def _paper_value(lookup, image, method, column):
    entry = lookup.get((image, method, column))
    return (entry.value, entry.note) if entry is not None else (None, "")


def _baseline(spec: ExperimentSpec):
    """The sampler a paper table's differences are taken against; a spec without one does not fit
    the layout (the report then shows its plain results)."""
    baseline = baseline_sampler(spec)
    if baseline is None:
        raise LookupError(f"the spec has no baseline sampler (its preset's is "
                          f"{getattr(declared_report(spec), 'baseline', None)!r})")
    return baseline


def _psnr_grid_table(spec: ExperimentSpec, rows, stem: str, *, table: str, title: str) -> list[ComparisonTable]:
    """Tables III and VI: image x method rows, ratio columns, plus the average over images."""
    lookup = published_lookup(table)
    labels = image_labels(spec.scenes)
    columns = tuple(column_label(b.value) for b in spec.budgets)
    cells = spec.cells()
    groups = group_rows(rows, "unknown", "scene", "sampler_label", "budget_value")
    out = []
    for unknown in spec.unknown:
        comparisons = []
        # sampler label -> column -> each image's PSNR (None where it has none)
        per_method: defaultdict[str, defaultdict[str, list[float | None]]] = defaultdict(lambda: defaultdict(list))
        for scene in labels:
            image = labels[scene]
            for sampler in spec.samplers:
                for budget in spec.budgets:
                    column = column_label(budget.value)
                    cell = next(c for c in cells if c.scene == scene and c.unknown == unknown
                                and c.sampler == sampler and c.budget == budget)
                    found = groups.get((unknown, scene, sampler.label, budget.value), [])
                    ours = mean_of_present(r["psnr"] for r in found) if cell.ratio is not None else None
                    per_method[sampler.label][column].append(ours)
                    paper, note = _paper_value(lookup, paper_image(scene), sampler.label, column)
                    if cell.ratio is None:
                        note = ("infeasible under the memory model; " + note).strip("; ")
                    comparisons.append(Comparison(image, sampler.label, column, ours, paper, len(found), note))
        if len(labels) > 1:
            for sampler in spec.samplers:
                for column in columns:
                    values = per_method[sampler.label][column]
                    ours = mean_of_present(values) if values and all(v is not None for v in values) else None
                    paper, note = _paper_value(lookup, "Average", sampler.label, column)
                    comparisons.append(Comparison("Average", sampler.label, column, ours, paper,
                                                  sum(1 for v in values if v is not None), note, summary=True))
        out.append(ComparisonTable(f"{stem}_{unknown}", f"{title} ({spec.name})", table, unknown, columns,
                                   tuple(comparisons), notes=spec.notes))
    return out


def _table1(spec, rows, stem):
    lookup = published_lookup("I")
    labels = image_labels(spec.scenes)
    columns = tuple(column_label(b.value) for b in spec.budgets)
    groups = group_rows(rows, "scene", "budget_value")
    comparisons, per_column = [], defaultdict(list)
    for scene, image in labels.items():
        for budget in spec.budgets:
            found = groups.get((scene, budget.value), [])
            ours = mean_of_present(r["t_pos_s"] * 1e3 for r in found)
            column = column_label(budget.value)
            per_column[column].append(ours)
            paper, note = _paper_value(lookup, paper_image(scene), "proposed", column)
            comparisons.append(Comparison(image, "proposed", column, ours, paper, len(found), note))
    for column in columns:
        paper, note = _paper_value(lookup, "Average", "proposed", column)
        comparisons.append(Comparison("Average", "proposed", column, mean_of_present(per_column[column]), paper,
                                      len(per_column[column]), note, summary=True))
    engines = sorted({json.loads(r["extra"]).get("sampler_info", {}).get("engine", "?") for r in rows if r.get("extra")})
    notes = spec.notes + ((f"Sampler engine(s) that ran: {', '.join(engines)}.",) if engines else ())
    return [ComparisonTable(stem, f"Table I: running time of the proposed sampler, ms ({spec.name})", "I",
                            spec.unknown[0], columns, tuple(comparisons), unit="ms", digits=3, notes=notes)]


def _table2(spec, rows, stem):
    lookup = published_lookup("II")
    columns = ("actual sampling ratio", "average PSNR (dB)", "PSNR difference (dB)")
    out = []
    baseline = _baseline(spec)
    for unknown in spec.unknown:
        groups = group_rows([r for r in rows if r["unknown"] == unknown], "sampler_label")
        grid = mean_of_present(r["psnr"] for r in groups.get((baseline.label,), []))
        comparisons = []
        for sampler in spec.samplers:
            found = groups.get((sampler.label,), [])
            ratio, psnr = mean_of_present(r["ratio_achieved"] for r in found), mean_of_present(r["psnr"] for r in found)
            values = {"actual sampling ratio": ratio, "average PSNR (dB)": psnr,
                      "PSNR difference (dB)": None if sampler == baseline or psnr is None or grid is None
                      else psnr - grid}
            for column in columns:
                paper, note = _paper_value(lookup, "Fig. 9 image", sampler.label, column)
                comparisons.append(Comparison(image_labels(spec.scenes)[spec.scenes[0]], sampler.label, column,
                                              values[column], paper,
                                              len(found), note))
        out.append(ComparisonTable(f"{stem}_{unknown}", f"Table II: four sampling patterns at xi = 0.1 ({spec.name})",
                                   "II", unknown, columns, tuple(comparisons), unit="ratio / dB", digits=4,
                                   notes=spec.notes))
    return out


def table4_comparison() -> ComparisonTable:
    """Table IV from the memory model (:func:`sparsescan.budget.max_ratio`), beside the published
    percentages.

    Returns
    -------
    ComparisonTable
        One row per method, one column per chi: our xi, the paper's and the difference.
    """
    from ..budget import max_ratio

    lookup = published_lookup("IV")
    # The paper's rows, by sampler: each one's memory model is its registry entry's.
    models = (("Uniform grid", "grid"), ("[12]", "oracle"), ("[13]", "twostage"), ("This work", "knn"))
    columns = tuple(column_label(c) for c in (0.05, 0.10, 0.15, 0.20, 0.25))
    comparisons = []
    for label, model in models:
        for chi, column in zip((0.05, 0.10, 0.15, 0.20, 0.25), columns):
            xi = max_ratio(model, chi, bits=8, alpha=0.5)
            paper, note = _paper_value(lookup, "all", label, column)
            comparisons.append(Comparison("all", label, column, None if xi is None else 100 * xi, paper, 0, note))
    return ComparisonTable("table4", "Table IV: xi derived from chi (eq. 17, 21, 32; n = 8, alpha = 0.5), percent",
                           "IV", "-", columns, tuple(comparisons), unit="%", digits=2,
                           notes=("Arithmetic from sparsescan.budget.max_ratio; no trials.",))


def _table5(spec, rows, stem):
    lookup = published_lookup("V")
    columns = tuple(column_label(b.value) for b in spec.budgets)
    cells = spec.cells()
    out = []
    for unknown in spec.unknown:
        groups = group_rows([r for r in rows if r["unknown"] == unknown], "sampler_label", "budget_value", "scene")
        comparisons = []
        for sampler in spec.samplers:
            for budget in spec.budgets:
                column = column_label(budget.value)
                feasible = any(c.sampler == sampler and c.budget == budget and c.ratio is not None for c in cells)
                per_image = [mean_of_present(r["ratio_achieved"] for r in groups.get((sampler.label, budget.value, s), []))
                             for s in spec.scenes]
                present = [v for v in per_image if v is not None]
                ours = 100 * mean(present) if feasible and len(present) == len(per_image) else None
                paper, note = _paper_value(lookup, "six-image mean", sampler.label, column)
                comparisons.append(Comparison("six-image mean", sampler.label, column, ours, paper,
                                              sum(len(groups.get((sampler.label, budget.value, s), []))
                                                  for s in spec.scenes), note, summary=True))
        out.append(ComparisonTable(f"{stem}_{unknown}", f"Table V: measured sampling ratio, percent ({spec.name})",
                                   "V", unknown, columns, tuple(comparisons), unit="%", digits=4, notes=spec.notes))
    return out


def _fig8(spec, rows, stem):
    lookup = published_lookup("fig8")
    pilot = float(spec.metadata.get("pilot_ratio", 0.1))
    baseline = _baseline(spec)
    additive = [s for s in spec.samplers if s != baseline]
    grid_label = baseline.label
    columns = tuple("+" + column_label(b.value - pilot) for b in spec.budgets)
    out = []
    for unknown in spec.unknown:
        mine = [r for r in rows if r["unknown"] == unknown]
        # Gains are paired per image: each image's pattern PSNR minus that image's grid PSNR.
        grid = {s: mean_of_present(r["psnr"] for r in mine if r["scene"] == s and r["sampler_label"] == grid_label)
                for s in spec.scenes}
        gains: dict[tuple[str, str], float | None] = {}
        comparisons = []
        for sampler in additive:
            for budget, column in zip(spec.budgets, columns):
                per_image = []
                for scene in spec.scenes:
                    value = mean_of_present(r["psnr"] for r in mine if r["scene"] == scene and r["sampler_label"] == sampler.label
                                  and r["budget_value"] == budget.value)
                    grid_psnr = grid[scene]
                    if value is not None and grid_psnr is not None:
                        per_image.append(value - grid_psnr)
                gain = mean(per_image) if len(per_image) == len(spec.scenes) else None
                gains[(sampler.label, column)] = gain
                comparisons.append(Comparison("mean over images", sampler.label, column, gain, None, len(per_image),
                                              "PSNR gain over the 10% grid, dB; the paper gives Fig. 8 as a plot",
                                              summary=True))
        best = {c: max((gain for s in additive if (gain := gains[(s.label, c)]) is not None), default=None)
                for c in columns}
        for column in ("+1%", "+10%"):
            paper, note = _paper_value(lookup, "not named", "k-NN gain over grid", column)
            comparisons.append(Comparison("summary", "best pattern's gain", column, best.get(column), paper, 0,
                                          note + "; ours: the best of the three patterns", summary=True))
        square = [s for s in additive if s.params.get("neighbourhood") == "square"]
        diamond = [s for s in additive if s.params.get("neighbourhood") == "diamond"]
        if square and diamond:
            pairs = [(gains[(square[0].label, c)], gains[(diamond[0].label, c)]) for c in columns]
            gaps = [first - second for first, second in pairs if first is not None and second is not None]
            for name, value in (("mean", mean(gaps) if gaps else None), ("min", min(gaps, default=None)),
                                ("max", max(gaps, default=None))):
                paper, note = _paper_value(lookup, "not named", "square minus diamond", name)
                comparisons.append(Comparison("summary", "square minus diamond", name, value, paper, len(gaps), note,
                                              summary=True))
        out.append(ComparisonTable(f"{stem}_{unknown}", f"Fig. 8: PSNR gain of k-NN added points over the 10% grid ({spec.name})",
                                   "fig8", unknown, columns + ("mean", "min", "max"), tuple(comparisons), notes=spec.notes))
    return out


#: The rows of each image in the Fig. 11 table (its figures read them by these names).
FIG11_GRID_ROW, FIG11_PROPOSED_ROW, FIG11_GAIN_ROW = "grid PSNR", "4-NN square PSNR", "gain"


def fig11_gains(spec: ExperimentSpec, rows: Sequence[Row], unknown: str
                ) -> dict[tuple[str, str], tuple[float | None, float | None, float | None, int, int]]:
    """``{(image, column): (grid PSNR, 4-NN PSNR, gain, grid trials, 4-NN trials)}`` for one
    unknown-pixel convention: the baseline (the grid) against the spec's first other sampler."""
    baseline = _baseline(spec)
    grid_label = baseline.label
    others = [s.label for s in spec.samplers if s != baseline]
    if not others:
        raise LookupError(f"the spec has no sampler to compare with its baseline {grid_label!r}")
    knn_label = others[0]
    mine = group_rows([r for r in rows if r["unknown"] == unknown], "scene", "sampler_label", "budget_value")
    labels = image_labels(spec.scenes)
    out = {}
    for scene in labels:
        for budget in spec.budgets:
            grid_rows = mine.get((scene, grid_label, budget.value), [])
            knn_rows = mine.get((scene, knn_label, budget.value), [])
            grid = mean_of_present(r["psnr"] for r in grid_rows)
            knn = mean_of_present(r["psnr"] for r in knn_rows)
            gain = knn - grid if grid is not None and knn is not None else None
            out[(labels[scene], column_label(budget.value))] = (grid, knn, gain, len(grid_rows), len(knn_rows))
    return out


def _fig11(spec, rows, stem):
    lookup = published_lookup("fig11")
    columns = tuple(column_label(b.value) for b in spec.budgets)
    labels = image_labels(spec.scenes)
    out = []
    for unknown in spec.unknown:
        gains = fig11_gains(spec, rows, unknown)
        comparisons = []
        for scene, image in labels.items():
            for column in columns:
                grid, knn, gain, grid_trials, knn_trials = gains[(image, column)]
                paper, note = _paper_value(lookup, paper_image(scene), "gain 4-NN square - grid", column)
                comparisons.append(Comparison(image, FIG11_GRID_ROW, column, grid, None, grid_trials, ""))
                comparisons.append(Comparison(image, FIG11_PROPOSED_ROW, column, knn, None, knn_trials, ""))
                comparisons.append(Comparison(image, FIG11_GAIN_ROW, column, gain, paper, min(grid_trials, knn_trials), note))
        for column in columns:
            values = [gains[(image, column)][2] for image in labels.values()]
            present = [v for v in values if v is not None]
            ours = mean(present) if present and len(present) == len(values) else None
            paper, note = _paper_value(lookup, "Average", "gain 4-NN square - grid", column)
            comparisons.append(Comparison(f"Average ({len(labels)} images)", FIG11_GAIN_ROW, column, ours, paper,
                                          len(values), note, summary=True))
        out.append(ComparisonTable(f"{stem}_{unknown}", f"Fig. 11: PSNR of grid and 4-NN square with L1-TV2, and the gain ({spec.name})",
                                   "fig11", unknown, columns, tuple(comparisons), notes=spec.notes))
    return out


_BUILDERS = {"table1": _table1, "table2": _table2, "table3": lambda s, r, stem: _psnr_grid_table(
    s, r, stem, table="III", title="Table III: PSNR of the reconstructed image"), "table5": _table5,
    "table6": lambda s, r, stem: _psnr_grid_table(s, r, stem, table="VI",
                                                  title="Table VI: PSNR for a specified memory space"),
    "fig8": _fig8, "fig11": _fig11}


def comparison_tables(spec: ExperimentSpec, rows: Sequence[Row], *,
                      stem: str | None = None) -> list[ComparisonTable]:
    """The paper-layout tables of one preset spec from its store rows.

    Parameters
    ----------
    spec
        A preset's spec (``spec.metadata["preset"]``); any other spec has no paper layout.
    rows
        Its finished trials (:meth:`ResultStore.rows_for`).
    stem
        Prefix of the tables' keys (default: the spec name's sanitised file stem).

    Returns
    -------
    list of ComparisonTable
        One per unknown-pixel convention, our mean beside the paper's value in every cell; []
        for a spec that is not a preset (its results are :func:`cell_results`).
    """
    preset = spec.metadata.get("preset")
    builder = _BUILDERS.get(preset) if isinstance(preset, str) else None
    if builder is None:
        return []
    return builder(spec, rows, stem if stem is not None else file_stems([spec.name])[spec.name])


__all__ = ["FIG11_GAIN_ROW", "FIG11_GRID_ROW", "FIG11_PROPOSED_ROW", "comparison_tables", "fig11_gains",
           "table4_comparison"]
