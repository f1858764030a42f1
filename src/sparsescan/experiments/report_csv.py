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

from .cells import CELLS_CSV_HEADER, cells_csv_rows
from .comparison import CSV_HEADER, ComparisonTable
from .report_model import SpecReport
from .report_paths import output_file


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
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def write_spec_csv(out: Path, report: SpecReport) -> list[str]:
    """Write a spec's CSV files into ``out``: a preset's comparisons and its results per cell, or
    any other spec's results per cell.

    Parameters
    ----------
    out
        The report's folder.
    report
        The spec's part of the report model.

    Returns
    -------
    list of str
        The files written, ``<stem>.csv`` first.
    """
    main = output_file(out, f"{report.stem}.csv")
    if not report.preset:
        write_csv(main, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
        return [str(main)]
    write_csv(main, CSV_HEADER, [row for table in report.tables for row in table.csv_rows()])
    cells = output_file(out, f"{report.stem}_cells.csv")
    write_csv(cells, CELLS_CSV_HEADER, cells_csv_rows(report.cells))
    return [str(main), str(cells)]


def write_table4_csv(out: Path, table: ComparisonTable) -> str:
    """Write ``table4.csv`` into ``out``; returns its path."""
    path = output_file(out, "table4.csv")
    write_csv(path, CSV_HEADER, table.csv_rows())
    return str(path)


__all__ = ["write_csv", "write_spec_csv", "write_table4_csv"]
