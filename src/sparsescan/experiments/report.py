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

The report is a model and renderers: :func:`sparsescan.experiments.report_model.read_report`
builds a frozen model of the store, :func:`sparsescan.experiments.pattern_panels.recompute_panels`
adds the pattern panels (recomputed trials), and the Markdown, CSV, figures and HTML renderers
(``report_markdown``, ``report_csv``, ``figures``, ``html_report``) each read the model; this module
only orders those steps and collects the files.

Every file name is built from store content (a spec's name), so it is sanitised
(:func:`file_stems`) and checked to resolve inside the output folder before anything is written:
a store is something people hand each other.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..files import write_output_text
from .cells import FIELD_METRIC_KEYS, CellResult, cell_results
from .comparison import Comparison, ComparisonTable
from .paper_layout import comparison_tables, table4_comparison
from .paper_layout import fig11_gains as fig11_gains  # a public helper of the figures, importable from here as before
from .presets import ARITHMETIC
from .report_csv import CELLS_CSV_HEADER, CSV_HEADER, write_spec_csv, write_table4_csv
from .report_markdown import write_index, write_spec_markdown, write_table4_markdown
from .report_model import read_report
from .report_paths import file_stems, image_labels, output_file, paper_image


@dataclass(frozen=True)
class ReportSummary:
    """What :func:`write_report` wrote: the folder, every file in order, the specs, and per spec
    how many planned trials are not in the store yet."""

    directory: str
    files: tuple
    specs: tuple
    missing_trials: dict = field(default_factory=dict)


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
        for whole images; only with ``figures``).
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
    say = progress or (lambda message: None)
    report = read_report(store_path, progress=say)
    files: list[str] = []
    for spec_report in report.specs:
        files.append(write_spec_markdown(out, spec_report))
        files += write_spec_csv(out, spec_report)
    if report.table4 is not None:
        files += [write_table4_markdown(out, report.table4), write_table4_csv(out, report.table4)]
    figure_files: dict[str, list[str]] = {}
    if figures:
        from . import figures as plots

        if panels:
            from .pattern_panels import recompute_panels

            report = recompute_panels(report, progress=say)
        for spec_report in report.specs:
            say(f"figures of {spec_report.spec.name}")
            figure_files[spec_report.stem] = (plots.spec_figures(out, spec_report)
                                              + plots.panel_figures(out, spec_report))
            files += figure_files[spec_report.stem]
    files.append(write_index(out, report, files))
    if html:
        from .html_report import render_report

        say("index.html")
        page = output_file(out, "index.html")
        write_output_text(page, render_report(report, figure_files))
        files.append(str(page))
    return ReportSummary(str(out), tuple(files), tuple(s.spec.name for s in report.specs), report.missing_trials)


__all__ = ["CELLS_CSV_HEADER", "CSV_HEADER", "CellResult", "Comparison", "ComparisonTable", "FIELD_METRIC_KEYS",
           "ReportSummary", "cell_results", "comparison_tables", "file_stems", "image_labels",
           "output_file", "paper_image", "table4_comparison", "write_report", "ARITHMETIC"]
