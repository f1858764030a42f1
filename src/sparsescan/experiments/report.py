"""Tables and figures from a results store, laid out like the paper's, beside the published values.

For every spec in the store: a Markdown and a CSV table per preset (and per unknown-pixel
convention) holding our value, the published value and the difference; figures with matplotlib
(PSNR vs ratio per image and method, Fig. 11-style gain bars, Fig. 7/10-style pattern and
reconstruction panels); and one self-contained ``index.html`` holding all of it (figures embedded).
Table IV is arithmetic; it is written when the store holds one of the paper's presets.

A preset's CSV is long-format, one comparison per line:
``table,unknown,image,method,column,ours,published,difference,trials,note``. Every spec also gets
its per-cell results (:func:`cell_results`: mean PSNR, gain over the grid, achieved ratio, times,
field metrics where the trials carry them), one cell per line (:data:`CELLS_CSV_HEADER`): the
main CSV of a spec that is not a preset, ``<stem>_cells.csv`` beside a preset's.

Every file name is built from store content (a spec's name), so it is sanitised
(:func:`file_stems`) and checked to resolve inside the output folder before anything is written:
a store is something people hand each other.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..files import write_output_text, written_output
from .cells import (CELLS_CSV_HEADER, FIELD_METRIC_KEYS, CellResult, cell_results, cells_csv_rows, cells_markdown,
                    markdown_text)
from .comparison import CSV_HEADER, Comparison, ComparisonTable
from .paper_layout import comparison_tables, table4_comparison
from .paper_layout import fig11_gains as fig11_gains  # a public helper of the figures, importable from here as before
from .presets import ARITHMETIC
from .report_paths import file_stems, image_labels, output_file, paper_image
from .spec import ExperimentSpec
from .store import ResultStore

# ------------------------------------------------------------------------------------ writing


@dataclass(frozen=True)
class ReportSummary:
    directory: str
    files: tuple
    specs: tuple
    missing_trials: dict = field(default_factory=dict)


@dataclass
class SpecReport:
    """What the report holds for one spec (the HTML page is built from these)."""

    spec: ExperimentSpec
    stem: str
    rows: list
    planned: int
    failures: int
    tables: list
    cells: list
    cpu_s: float
    wall_s: float
    figures: list = field(default_factory=list)
    #: Why a spec that names a preset is shown as plain results (its grid does not fit the
    #: preset's layout: a store edited by hand, or handed over damaged); "" otherwise.
    layout_note: str = ""

    @property
    def preset(self) -> bool:
        """Whether the spec is shown in a preset's paper layout."""
        return bool(self.tables)


def write_report(store_path: str | os.PathLike[str], out_dir: str | os.PathLike[str], *, figures: bool = True,
                 panels: bool = True, html: bool = True,
                 progress: Callable[[str], None] | None = None) -> ReportSummary:
    """Write every table and figure of the specs in ``store_path`` under ``out_dir``, and (``html``)
    ``index.html``, one self-contained page holding them all.

    Every file name comes from :func:`file_stems` and is checked by :func:`output_file` to land
    inside ``out_dir``.

    Parameters
    ----------
    store_path
        A results store (opened read-only).
    out_dir
        The folder to write into (created when missing).
    figures
        Also write the PNG figures.
    panels
        Also write the Fig. 7 / Fig. 10 panels (they recompute a few trials, which takes a while
        for whole images).
    html
        Also write ``index.html``.
    progress
        ``progress(message)``, called before each step.

    Returns
    -------
    ReportSummary
        What was written and, per spec, how many planned trials are not in the store yet (the
        tables then show partial means).

    Raises
    ------
    StoreError
        ``store_path`` is not a readable results store.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files, missing = [], {}
    say = progress or (lambda message: None)
    reports = []
    with ResultStore(store_path, readonly=True) as store:
        stored = store.specs()
        stems = file_stems(entry.name for entry in stored)
        for entry in stored:
            spec = ExperimentSpec.from_dict(entry.spec, source=f"{store_path}: spec {entry.name!r}")
            rows = store.rows_for(spec)
            planned = len(spec.expand())
            missing[spec.name] = planned - len(rows)
            say(f"tables of {spec.name} ({len(rows)}/{planned} trials)")
            stem = stems[entry.name]
            layout_note = ""
            try:
                tables = comparison_tables(spec, rows, stem=stem)
            except (LookupError, StopIteration, TypeError, ValueError, ArithmeticError) as exc:
                tables = []
                layout_note = (f"The spec names preset {spec.metadata.get('preset')!r} but its grid does not fit that "
                               f"table's layout ({type(exc).__name__}: {exc}); shown as plain results.")
            reports.append(SpecReport(
                spec, stem, rows, planned, len(store.failures(spec.name)), tables, cell_results(spec, rows),
                sum(r.get("cpu_s") or 0.0 for r in rows), sum(r.get("wall_s") or 0.0 for r in rows),
                layout_note=layout_note))
    for report in reports:
        files += _write_spec_tables(out, report)
    # Table IV is the memory model behind the presets' chi budgets: it belongs to a store of presets.
    table4 = table4_comparison() if any(r.preset for r in reports) else None
    if table4 is not None:
        files += _write_table4(out, table4)
    if figures:
        from . import figures as plots

        for report in reports:
            say(f"figures of {report.spec.name}")
            report.figures += plots.spec_figures(out, report.spec, report.rows, report.tables, stem=report.stem,
                                                 cells=report.cells)
            if panels and report.spec.metadata.get("preset") in ("fig8", "fig11"):
                say(f"pattern panels of {report.spec.name} (recomputing a few trials)")
                report.figures += plots.pattern_panels(out, report.spec, stem=report.stem)
            files += report.figures
    index = output_file(out, "README.md")
    write_output_text(index, _index(reports, files))
    files.append(str(index))
    if html:
        from .html_report import render_report

        say("index.html")
        page = output_file(out, "index.html")
        write_output_text(page, render_report(reports, table4, store_name=Path(store_path).name))
        files.append(str(page))
    return ReportSummary(str(out), tuple(files), tuple(r.spec.name for r in reports), missing)


def _spec_header(report: SpecReport) -> list[str]:
    spec = report.spec
    counts = (f"Trials in the store: {len(report.rows)} of {report.planned} planned"
              + (f"; {report.failures} failed (see the store's failures table)" if report.failures else "")
              + f". Compute: {report.cpu_s:.0f} CPU-seconds over the trials ({report.wall_s:.0f} s of trial wall time).")
    return ([spec.description, ""] if spec.description else []) + [counts, ""] + (
        [report.layout_note, ""] if report.layout_note else [])


def _write_csv(path: Path, header, rows) -> None:
    with written_output(path) as scratch, scratch.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def _write_spec_tables(out: Path, report: SpecReport) -> list[str]:
    markdown = output_file(out, f"{report.stem}.md")
    parts = [f"## {markdown_text(report.spec.name)}", ""] + _spec_header(report)
    if report.preset:
        parts += [t.to_markdown() for t in report.tables]
    else:
        parts.append(cells_markdown(report.spec, report.cells))
    write_output_text(markdown, "\n".join(parts))
    main_csv = output_file(out, f"{report.stem}.csv")
    written = [str(markdown), str(main_csv)]
    if report.preset:
        _write_csv(main_csv, CSV_HEADER, [row for table in report.tables for row in table.csv_rows()])
        cells_csv = output_file(out, f"{report.stem}_cells.csv")
        _write_csv(cells_csv, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
        written.append(str(cells_csv))
    else:
        _write_csv(main_csv, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
    return written


def _write_table4(out: Path, table: ComparisonTable) -> list[str]:
    markdown, table_csv = output_file(out, "table4.md"), output_file(out, "table4.csv")
    write_output_text(markdown, "\n".join(["## table4", "", table.to_markdown()]))
    _write_csv(table_csv, CSV_HEADER, table.csv_rows())
    return [str(markdown), str(table_csv)]


def _index(reports, files) -> str:
    lines = ["# sparsescan report", "", "index.html holds every table and figure on one page.", "",
             "| spec | files | trials missing |", "|---|---|---|"]
    lines += [f"| {markdown_text(r.spec.name)} | {r.stem}.* | {r.planned - len(r.rows)} |" for r in reports]
    lines += ["", "Files:", ""] + [f"- {Path(f).name}" for f in files]
    return "\n".join(lines) + "\n"


__all__ = ["CELLS_CSV_HEADER", "CSV_HEADER", "CellResult", "Comparison", "ComparisonTable", "FIELD_METRIC_KEYS",
           "ReportSummary", "cell_results", "comparison_tables", "file_stems", "image_labels",
           "output_file", "paper_image", "table4_comparison", "write_report", "ARITHMETIC"]
