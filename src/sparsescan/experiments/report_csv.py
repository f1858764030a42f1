"""The report as CSV, a renderer of the report model (:mod:`sparsescan.experiments.report_model`).

A preset's ``<stem>.csv`` is long-format, one comparison per line (:data:`CSV_HEADER`:
``table,unknown,image,method,column,ours,published,difference,trials,note``) and its results per
cell go to ``<stem>_cells.csv`` (:data:`CELLS_CSV_HEADER`); any other spec's ``<stem>.csv`` holds
its results per cell. ``table4.csv`` is Table IV's comparisons.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..files import written_output
from .cells import FIELD_METRIC_KEYS, CellResult
from .comparison import ComparisonTable
from .report_model import SpecReport
from .report_paths import output_file


#: A preset's CSV: one comparison per line.
CSV_HEADER = ["table", "unknown", "image", "method", "column", "ours", "published", "difference", "trials", "note"]
#: The per-cell CSV: one cell per line; the field metrics' columns follow (empty where a trial
#: carries none).
CELLS_CSV_HEADER = ["unknown", "image", "scene", "sampler", "reconstructor", "budget_kind", "budget_value", "ratio",
                    "trials", "planned", "psnr", "gain_over_grid", "ratio_achieved", "memory_ratio", "t_pos_ms",
                    "sample_ms", "reconstruct_s", "iterations"] + list(FIELD_METRIC_KEYS)


def csv_number(value: float | None) -> str:
    """A number for a CSV cell: its repr (round-trip exact), or "" for None.

    Parameters
    ----------
    value
        The number, or None.

    Returns
    -------
    str
        The text.
    """
    return "" if value is None else repr(float(value))


def comparison_csv_rows(table: ComparisonTable) -> list[list[Any]]:
    """The CSV rows of a paper-layout ``table``, one per comparison, in the columns of :data:`CSV_HEADER`."""
    out = []
    for c in table.comparisons:
        out.append([table.table, table.unknown, c.image, c.method, c.column, csv_number(c.ours), csv_number(c.published),
                    csv_number(c.difference), c.trials, c.note])
    return out


def cells_csv_rows(cells: Iterable[CellResult]) -> list[list[Any]]:
    """The per-cell results as CSV rows, in the columns of :data:`CELLS_CSV_HEADER`.

    Parameters
    ----------
    cells
        The cells.

    Returns
    -------
    list of list
        One row per cell.
    """
    out = []
    for c in cells:
        out.append([c.unknown, c.image, c.scene, c.sampler, c.reconstructor, c.budget_kind, repr(c.budget_value),
                    csv_number(c.ratio), c.trials, c.planned] + [csv_number(getattr(c, name)) for name in
                   ("psnr", "gain", "ratio_achieved", "memory_ratio", "t_pos_ms", "sample_ms", "reconstruct_s",
                    "iterations")] + [csv_number(c.metrics.get(k)) for k in FIELD_METRIC_KEYS])
    return out


def write_csv(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Write one CSV file: ``header``, then ``rows``.

    Parameters
    ----------
    path
        The file (from :func:`sparsescan.experiments.report_paths.output_file`).
    header
        The column names.
    rows
        The lines.
    """
    with written_output(path) as scratch, scratch.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def write_spec_csv(out: Path, report: SpecReport) -> list[str]:
    """Write a spec's CSV files into ``out`` (a preset's comparisons and its results per cell, or
    any other spec's results per cell) and return their paths, ``<stem>.csv`` first."""
    main = output_file(out, f"{report.stem}.csv")
    if not report.preset:
        write_csv(main, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
        return [str(main)]
    write_csv(main, CSV_HEADER, [row for table in report.tables for row in comparison_csv_rows(table)])
    cells = output_file(out, f"{report.stem}_cells.csv")
    write_csv(cells, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
    return [str(main), str(cells)]


def write_table4_csv(out: Path, table: ComparisonTable) -> str:
    """Write ``table4.csv`` into ``out``; returns its path."""
    path = output_file(out, "table4.csv")
    write_csv(path, CSV_HEADER, comparison_csv_rows(table))
    return str(path)


__all__ = ["CELLS_CSV_HEADER", "CSV_HEADER", "cells_csv_rows", "comparison_csv_rows", "csv_number", "write_csv",
           "write_spec_csv", "write_table4_csv"]
