"""The report as Markdown, a renderer of the report model (:mod:`sparsescan.experiments.report_model`):
``<stem>.md`` per spec (a preset's paper-layout tables, any other spec's results per cell),
``table4.md`` and the ``README.md`` that lists every file.

Every file name comes from the spec's sanitised stem and goes through
:func:`sparsescan.experiments.report_paths.output_file`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .cells import cells_markdown, markdown_text
from .comparison import ComparisonTable
from .report_model import Report, SpecReport
from .report_paths import output_file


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
    """One spec's Markdown: its header, then a preset's paper-layout tables or the results per cell.

    Parameters
    ----------
    report
        The spec's part of the report model.

    Returns
    -------
    str
        The text of ``<stem>.md``.
    """
    parts = [f"## {markdown_text(report.spec.name)}", ""] + spec_header(report)
    if report.preset:
        parts += [t.to_markdown() for t in report.tables]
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
    return "\n".join(["## table4", "", table.to_markdown()])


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


def write_spec_markdown(out: Path, report: SpecReport) -> str:
    """Write ``<stem>.md`` of one spec (:func:`spec_markdown`) into ``out``; returns its path."""
    path = output_file(out, f"{report.stem}.md")
    path.write_text(spec_markdown(report), encoding="utf-8")
    return str(path)


def write_table4_markdown(out: Path, table: ComparisonTable) -> str:
    """Write ``table4.md`` (:func:`table4_markdown`) into ``out``; returns its path."""
    path = output_file(out, "table4.md")
    path.write_text(table4_markdown(table), encoding="utf-8")
    return str(path)


def write_index(out: Path, report: Report, files: Sequence[str]) -> str:
    """Write ``README.md`` (:func:`index_markdown`) into ``out``; returns its path."""
    path = output_file(out, "README.md")
    path.write_text(index_markdown(report, files), encoding="utf-8")
    return str(path)


__all__ = ["index_markdown", "spec_header", "spec_markdown", "table4_markdown", "write_index", "write_spec_markdown",
           "write_table4_markdown"]
