"""The report as data: a frozen model of a results store, which every renderer reads.

:func:`read_report` opens a store read-only and builds a :class:`Report`: per spec
(:class:`SpecReport`) its trial counts, its paper-layout tables where it is a preset whose grid
fits the layout (:mod:`sparsescan.experiments.paper_layout`), its results per cell
(:mod:`sparsescan.experiments.cells`), its baseline sampler and its preset's declaration
(:mod:`sparsescan.experiments.preset_report`); and Table IV where the store holds a preset.
The store keeps numbers, not images: the pattern panels (:class:`PanelFigure`) are filled in by a
step of their own, :func:`sparsescan.experiments.pattern_panels.recompute_panels`, which recomputes
the trials they show.

The renderers (:mod:`~sparsescan.experiments.report_markdown`,
:mod:`~sparsescan.experiments.report_csv`, :mod:`~sparsescan.experiments.figures`,
:mod:`~sparsescan.experiments.html_report`) import this module and never the orchestrator
(:mod:`sparsescan.experiments.report`), which reads the model and calls them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cells import CellResult, baseline_sampler, cell_results
from .comparison import ComparisonTable
from .paper_layout import comparison_tables, table4_comparison
from .preset_report import PresetReport
from .presets import declared_report
from .report_paths import file_stems
from .spec_grid import ExperimentSpec
from .store import ResultStore

#: What a panel tile shows: a sampling pattern (a boolean mask) or a depth map scaled to [0, 1].
TILE_KINDS = ("pattern", "depth")


@dataclass(frozen=True)
class PanelTile:
    """One image of a panel figure, with its title; ``values`` is read-only."""

    values: np.ndarray
    kind: str
    title: str

    def __post_init__(self) -> None:
        if self.kind not in TILE_KINDS:
            raise ValueError(f"PanelTile kind must be one of {TILE_KINDS}; got {self.kind!r}")
        values = np.array(self.values, copy=True)
        if values.ndim != 2:
            raise ValueError(f"PanelTile values must be a 2-D image; got shape {values.shape}")
        values.flags.writeable = False
        object.__setattr__(self, "values", values)


@dataclass(frozen=True)
class PanelFigure:
    """A figure of recomputed trials: ``tiles`` row by row (every row as long), under ``title``;
    ``figure`` names its file (``<stem>_<figure>_panels.png``)."""

    figure: str
    title: str
    tiles: tuple[tuple[PanelTile, ...], ...]

    def __post_init__(self) -> None:
        widths = {len(row) for row in self.tiles}
        if not self.tiles or len(widths) != 1 or 0 in widths:
            raise ValueError("PanelFigure tiles must be non-empty rows of one length")


@dataclass(frozen=True)
class SpecReport:
    """What the report holds for one spec.

    ``stored`` of ``planned`` trials are in the store (``failures`` more failed); ``tables`` are
    its paper-layout tables (empty for a spec shown as plain results, whose ``layout_note`` says
    why when it names a preset); ``cells`` its results per cell; ``baseline`` the label of the
    sampler its gains are measured against; ``declaration`` its preset's, where it is shown as
    one; ``panels`` its pattern panels once recomputed.
    """

    spec: ExperimentSpec
    stem: str
    stored: int
    planned: int
    failures: int
    tables: tuple[ComparisonTable, ...]
    cells: tuple[CellResult, ...]
    cpu_s: float
    wall_s: float
    layout_note: str = ""
    baseline: str | None = None
    declaration: PresetReport | None = None
    panels: tuple[PanelFigure, ...] = ()

    @property
    def preset(self) -> bool:
        """Whether the spec is shown in a preset's paper layout."""
        return bool(self.tables)

    @property
    def missing(self) -> int:
        """Planned trials not in the store yet (the means are then partial)."""
        return self.planned - self.stored


@dataclass(frozen=True)
class Report:
    """A results store as the report shows it: one :class:`SpecReport` per spec, in the store's
    order, and Table IV where the store holds a preset (None otherwise)."""

    store_name: str
    specs: tuple[SpecReport, ...]
    table4: ComparisonTable | None = None

    @property
    def missing_trials(self) -> dict[str, int]:
        """Per spec name, how many planned trials are not in the store yet."""
        return {s.spec.name: s.missing for s in self.specs}


def read_report(store_path: str | os.PathLike[str], *,
                progress: Callable[[str], None] | None = None) -> Report:
    """The report model of a results store.

    Parameters
    ----------
    store_path
        A results store (opened read-only).
    progress
        ``progress(message)``, called before each spec's tables.

    Returns
    -------
    Report
        Every spec's counts, tables and cells (no panels: see
        :func:`sparsescan.experiments.pattern_panels.recompute_panels`).

    Raises
    ------
    StoreError
        ``store_path`` is not a readable results store.
    SpecError
        A stored spec does not pass the spec's checks (a store edited by hand).
    """
    say = progress or (lambda message: None)
    specs = []
    with ResultStore(store_path, readonly=True) as store:
        stored = store.specs()
        stems = file_stems(entry.name for entry in stored)
        for entry in stored:
            spec = ExperimentSpec.from_dict(entry.spec, source=f"{store_path}: spec {entry.name!r}")
            rows = store.rows_for(spec)
            planned = len(spec.expand())
            say(f"tables of {spec.name} ({len(rows)}/{planned} trials)")
            stem = stems[entry.name]
            layout_note = ""
            try:
                tables = comparison_tables(spec, rows, stem=stem)
            except (LookupError, StopIteration, TypeError, ValueError, ArithmeticError) as exc:
                tables = []
                layout_note = (f"The spec names preset {spec.metadata.get('preset')!r} but its grid does not fit that "
                               f"table's layout ({type(exc).__name__}: {exc}); shown as plain results.")
            baseline = baseline_sampler(spec)
            specs.append(SpecReport(
                spec, stem, len(rows), planned, len(store.failures(spec.name)), tuple(tables),
                tuple(cell_results(spec, rows)), sum(r.get("cpu_s") or 0.0 for r in rows),
                sum(r.get("wall_s") or 0.0 for r in rows), layout_note=layout_note,
                baseline=None if baseline is None else baseline.label,
                declaration=declared_report(spec) if tables else None))
    # Table IV is the memory model behind the presets' chi budgets: it belongs to a store of presets.
    table4 = table4_comparison() if any(s.preset for s in specs) else None
    return Report(Path(store_path).name, tuple(specs), table4)


__all__ = ["PanelFigure", "PanelTile", "Report", "SpecReport", "TILE_KINDS", "read_report"]
