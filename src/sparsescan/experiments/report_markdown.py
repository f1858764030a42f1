"""The report as Markdown, a renderer of the report model (:mod:`sparsescan.experiments.report_model`):
``<stem>.md`` per spec (a preset's paper-layout tables, :func:`comparison_markdown`; any other
spec's results per cell, :func:`cells_markdown`), ``table4.md`` and the ``README.md`` that lists
every file.

Every file name comes from the spec's sanitised stem and goes through
:func:`sparsescan.experiments.report_paths.output_file`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..files import write_output_text
from .cells import UNKNOWN_WORDS, CellResult, baseline_sampler, cell_columns, shown_value
from .comparison import ComparisonTable
from .report_model import Report, SpecReport
from .report_paths import output_file
from .spec_grid import ExperimentSpec


def spec_header(report: SpecReport) -> list[str]:
    """The lines that open a spec's part: its description, its trial counts and compute, and why
    a spec naming a preset is shown as plain results.

    Parameters
    ----------
    report
        The spec's part of the report model.

    Returns
    -------
    list of str
        Markdown lines.
    """
    spec = report.spec
    counts = (f"Trials in the store: {report.stored} of {report.planned} planned"
              + (f"; {report.failures} failed (see the store's failures table)" if report.failures else "")
              + f". Compute: {report.cpu_s:.0f} CPU-seconds over the trials ({report.wall_s:.0f} s of trial wall time).")
    return ([spec.description, ""] if spec.description else []) + [counts, ""] + (
        [report.layout_note, ""] if report.layout_note else [])


def spec_markdown(report: SpecReport) -> str:
    """The text of a spec's ``<stem>.md``: its header (:func:`spec_header`), then a preset's
    paper-layout tables or the results per cell."""
    parts = [f"## {markdown_text(report.spec.name)}", ""] + spec_header(report)
    if report.preset:
        parts += [comparison_markdown(t) for t in report.tables]
    else:
        parts.append(cells_markdown(report.spec, report.cells))
    return "\n".join(parts)


def table4_markdown(table: ComparisonTable) -> str:
    """Table IV's Markdown.

    Parameters
    ----------
    table
        The model's Table IV.

    Returns
    -------
    str
        The text of ``table4.md``.
    """
    return "\n".join(["## table4", "", comparison_markdown(table)])


def index_markdown(report: Report, files: Sequence[str]) -> str:
    """The ``README.md`` of a report folder: each spec's stem and missing trials, then every file.

    Parameters
    ----------
    report
        The model.
    files
        The files written before it.

    Returns
    -------
    str
        The text of ``README.md``.
    """
    lines = ["# sparsescan report", "", "index.html holds every table and figure on one page.", "",
             "| spec | files | trials missing |", "|---|---|---|"]
    lines += [f"| {markdown_text(s.spec.name)} | {s.stem}.* | {s.missing} |" for s in report.specs]
    lines += ["", "Files:", ""] + [f"- {Path(f).name}" for f in files]
    return "\n".join(lines) + "\n"


def comparison_markdown(table: ComparisonTable) -> str:
    """The Markdown of a paper-layout ``table``: a "###" heading, a legend, the table (each cell
    ``ours / paper (difference)`` where the paper gives values, ours alone where it gives none),
    then its notes."""
    fmt = f"{{:.{table.digits}f}}"

    def show(value):
        return "N/A" if value is None else fmt.format(value)

    lines = [f"### {table.title}", "",
             f"Unknown pixels: **{table.unknown}** ({UNKNOWN_WORDS.get(table.unknown, table.unknown)}). "
             + (f"Cells: ours / paper (difference), {table.unit}." if table.has_published
                else f"Cells: ours, {table.unit} (the paper gives no value here)."), ""]
    lines.append("| image | method | " + " | ".join(table.columns) + " |")
    lines.append("|---|---|" + "---|" * len(table.columns))
    flagged = False
    for image, method, row in table.laid_out():
        cells = []
        for c in row:
            if c is None:
                cells.append("")
                continue
            mark = " †" if "INCONSISTENT" in c.note else ""
            flagged |= bool(mark)
            text = show(c.ours)
            if table.has_published and (c.published is not None or "paper" in c.note or c.ours is None):
                text += f" / {show(c.published)}{mark}"
            if c.difference is not None:
                text += f" ({c.difference:+.{table.digits}f})"
            cells.append(text)
        lines.append(f"| {image} | {method} | " + " | ".join(cells) + " |")
    if flagged:
        lines += ["", "† The paper's row repeats another image's row digit for digit (see the note in the CSV)."]
    for note in table.notes:
        lines += ["", f"- {note}"]
    return "\n".join(lines) + "\n"


def cells_markdown(spec: ExperimentSpec, cells: Sequence[CellResult]) -> str:
    """The per-cell results as one Markdown table per unknown-pixel convention.

    Parameters
    ----------
    spec
        The experiment.
    cells
        Its :func:`cell_results`.

    Returns
    -------
    str
        The Markdown text.
    """
    columns = cell_columns(cells)
    grid = baseline_sampler(spec)
    parts = []
    for unknown in spec.unknown:
        mine = [c for c in cells if c.unknown == unknown]
        lines = [f"### {spec.name}: results per cell", "",
                 f"Unknown pixels: **{unknown}** ({UNKNOWN_WORDS.get(unknown, unknown)}). Means over each cell's "
                 "stored trials; no paper value exists for this experiment."
                 + (f" Gain: PSNR minus the grid sampler's ({grid.label}) in the same cell." if grid is not None
                    else ""), "",
                 "| image | sampler | reconstructor | budget | ξ | trials | " + " | ".join(h for _, h, _ in columns) + " |",
                 "|---|---|---|---|---|---|" + "---|" * len(columns)]
        for c in mine:
            values = [shown_value(c, key, fmt) for key, _, fmt in columns]
            ratio = "N/A (infeasible)" if c.ratio is None else f"{c.ratio:.4g}"
            names = " | ".join(markdown_text(text) for text in (c.image, c.sampler, c.reconstructor))
            lines.append(f"| {names} | {c.budget} | {ratio} | "
                         f"{c.trials}/{c.planned} | " + " | ".join(values) + " |")
        parts.append("\n".join(lines) + "\n")
    for note in spec.notes:
        parts.append(f"- {note}\n")
    return "\n".join(parts)


def markdown_text(text: str) -> str:
    """Text for a Markdown table cell: a "|" or a line break would split the row.

    Parameters
    ----------
    text
        Any text.

    Returns
    -------
    str
        ``text`` with "|" escaped and line breaks as spaces.
    """
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_spec_markdown(out: Path, report: SpecReport) -> str:
    """Write ``<stem>.md`` of one spec (:func:`spec_markdown`) into ``out``; returns its path."""
    path = output_file(out, f"{report.stem}.md")
    write_output_text(path, spec_markdown(report))
    return str(path)


def write_table4_markdown(out: Path, table: ComparisonTable) -> str:
    """Write ``table4.md`` (:func:`table4_markdown`) into ``out``; returns its path."""
    path = output_file(out, "table4.md")
    write_output_text(path, table4_markdown(table))
    return str(path)


def write_index(out: Path, report: Report, files: Sequence[str]) -> str:
    """Write ``README.md`` (:func:`index_markdown`) into ``out``; returns its path."""
    path = output_file(out, "README.md")
    write_output_text(path, index_markdown(report, files))
    return str(path)


__all__ = ["cells_markdown", "comparison_markdown", "index_markdown", "markdown_text", "spec_header", "spec_markdown",
           "table4_markdown", "write_index", "write_spec_markdown", "write_table4_markdown"]
