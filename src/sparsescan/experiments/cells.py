"""Per-cell results of a spec: every (scene, convention, sampler, budget, reconstructor) once, with
the means of its stored trials, the PSNR gain over the spec's grid sampler, the achieved ratio,
the times, and the field metrics (``sparsescan.metrics.field_metrics``) where trials carry them.

These are the report's plain results: the main table of an experiment that is no preset, and the
detail beside a preset's paper-layout tables (:mod:`sparsescan.experiments.report_model`); how a
table of them shows each column (:func:`cell_columns`, :func:`shown_value`) is here, shared by the
Markdown and HTML renderers.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from statistics import mean
from typing import Any

from ..metrics import field_metrics
from .presets import declared_report
from .report_paths import image_labels
from .spec_axes import SamplerSpec
from .spec_grid import ExperimentSpec

#: One trial as the store gives it back: column name -> value.
Row = Mapping[str, Any]

UNKNOWN_WORDS = {
    "zero": "kept as depth 0 in sampling and scoring, as the paper most likely did",
    "mask": "excluded: no return where the truth is unknown, and left out of PSNR",
    "-": "not applicable",
}


def mean_of_present(values: Iterable[float | None]) -> float | None:
    """Mean of the values present; a perfect reconstruction's inf PSNR counts (and shows as inf).

    Parameters
    ----------
    values
        Numbers, None or NaN where a trial has none.

    Returns
    -------
    float or None
        The mean of the numbers, or None when there are none.
    """
    present = [v for v in values if v is not None and not math.isnan(v)]
    return mean(present) if present else None


def group_rows(rows: Iterable[Row], *keys: str) -> dict[tuple[Any, ...], list[Row]]:
    """``rows`` grouped by the values of ``keys``, in first-seen order.

    Parameters
    ----------
    rows
        Store rows.
    *keys
        The columns to group by.

    Returns
    -------
    dict
        ``(value of each key) -> rows``.
    """
    groups: defaultdict[tuple[Any, ...], list[Row]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[k] for k in keys)].append(row)
    return groups


def _field_metric_keys() -> tuple[str, ...]:
    # The per-image metrics field_metrics returns, asked of it once, so this list cannot drift from it.
    import numpy as np

    record = field_metrics(np.ones(1), np.ones(1))
    return tuple(k for k, v in record.items() if isinstance(v, float))


#: The KITTI field metrics a trial may carry (``sparsescan.metrics.field_metrics``), and how the
#: report heads them.
FIELD_METRIC_KEYS = _field_metric_keys()
FIELD_METRIC_HEADINGS = {"rmse_mm": "RMSE (mm)", "mae_mm": "MAE (mm)", "irmse_per_km": "iRMSE (1/km)",
                         "imae_per_km": "iMAE (1/km)", "delta1": "δ<1.25", "delta2": "δ<1.25²", "delta3": "δ<1.25³"}


def trial_field_metrics(row: Row) -> dict[str, float]:
    """The field metrics of one stored trial: result columns of that name, or keys of its extra
    record (flat, or one level down, e.g. ``{"field_metrics": {...}}``).

    Parameters
    ----------
    row
        One store row.

    Returns
    -------
    dict
        Metric name -> value, for the metrics the trial has.
    """
    found = {k: row[k] for k in FIELD_METRIC_KEYS if row.get(k) is not None}
    extra = row.get("extra")
    if extra:
        try:
            extra = json.loads(extra) if isinstance(extra, str) else extra
        except ValueError:
            extra = {}
        places = [extra] + [v for v in extra.values() if isinstance(v, dict)] if isinstance(extra, dict) else []
        for place in places:
            for key in FIELD_METRIC_KEYS:
                value = place.get(key)
                if key not in found and isinstance(value, (int, float)) and not isinstance(value, bool):
                    found[key] = float(value)
    return found


@dataclass(frozen=True)
class CellResult:
    """One cell of a spec (scene, convention, sampler, budget, reconstructor) summarised over its
    stored trials: means, and the PSNR gain over the spec's grid sampler in the same cell."""

    scene: str
    image: str
    unknown: str
    sampler: str
    reconstructor: str
    budget_kind: str
    budget_value: float
    ratio: float | None  # the planned xi; None: infeasible under the memory model
    trials: int
    planned: int
    psnr: float | None = None
    gain: float | None = None
    ratio_achieved: float | None = None
    memory_ratio: float | None = None
    t_pos_ms: float | None = None
    sample_ms: float | None = None
    reconstruct_s: float | None = None
    iterations: float | None = None
    metrics: dict = field(default_factory=dict)  # field metrics, by FIELD_METRIC_KEYS
    reference: bool = False  # the grid sampler's own cell: the gains' reference

    @property
    def budget(self) -> str:
        return f"{self.budget_kind}={self.budget_value:g}"


def baseline_sampler(spec: ExperimentSpec) -> SamplerSpec | None:
    """The sampler every gain of ``spec`` is measured against.

    A preset's is the one its declaration names (:data:`sparsescan.experiments.presets.PRESET_REPORTS`);
    any other spec's is the one it declares (:attr:`ExperimentSpec.baseline`, by default its first
    uniform grid, the reference pattern of the paper's every comparison).

    Parameters
    ----------
    spec
        The experiment.

    Returns
    -------
    SamplerSpec or None
        None where the spec has no such sampler (it then has no gains).
    """
    declared = declared_report(spec)
    if declared is not None:
        return next((s for s in spec.samplers if s.label == declared.baseline), None)
    return next((s for s in spec.samplers if s.label == spec.baseline), None)


def cell_results(spec: ExperimentSpec, rows: Sequence[Row]) -> list[CellResult]:
    """Every cell of ``spec`` in its expansion order, each once, with the means of its stored trials.

    ``gain`` is the cell's PSNR minus the baseline sampler's (:func:`baseline_sampler`, the grid)
    in the cell of the same scene, convention, reconstructor and budget (or, when the baseline
    runs at one budget only, as Fig. 8's pilot grid does, at that budget); None where the spec has
    no baseline or either PSNR is missing.

    Parameters
    ----------
    spec
        The experiment.
    rows
        Its finished trials (:meth:`ResultStore.rows_for`).

    Returns
    -------
    list of CellResult
        Every cell, with trial counts, means, gain, achieved ratio and times.
    """
    labels = image_labels(spec.scenes)
    groups = group_rows(rows, "scene", "unknown", "sampler_label", "budget_kind", "budget_value", "reconstructor_label")
    grid = baseline_sampler(spec)
    grid_budgets = tuple(grid.budgets or spec.budgets) if grid is not None else ()

    def found(cell, sampler_label, budget):
        return groups.get((cell.scene, cell.unknown, sampler_label, budget.kind, budget.value, cell.reconstructor.label), [])

    out, seen = [], set()
    for cell in spec.cells():
        identity = (cell.scene, cell.unknown, cell.sampler.label, cell.budget, cell.reconstructor.label)
        if identity in seen:
            continue
        seen.add(identity)
        mine = found(cell, cell.sampler.label, cell.budget) if cell.ratio is not None else []
        planned = 0 if cell.ratio is None else (1 if cell.sampler.deterministic else spec.trials)
        psnr = mean_of_present(r.get("psnr") for r in mine)
        gain = None
        if grid is not None and psnr is not None and cell.sampler.label != grid.label:
            reference = cell.budget if cell.budget in grid_budgets else (grid_budgets[0] if len(grid_budgets) == 1 else None)
            grid_psnr = mean_of_present(r.get("psnr") for r in found(cell, grid.label, reference)) if reference else None
            gain = psnr - grid_psnr if grid_psnr is not None else None
        metrics = defaultdict(list)
        for row in mine:
            for key, value in trial_field_metrics(row).items():
                metrics[key].append(value)

        def scaled(name, factor=1.0):
            value = mean_of_present(r.get(name) for r in mine)
            return None if value is None else value * factor

        out.append(CellResult(
            scene=cell.scene, image=labels[cell.scene], unknown=cell.unknown, sampler=cell.sampler.label,
            reconstructor=cell.reconstructor.label, budget_kind=cell.budget.kind, budget_value=cell.budget.value,
            ratio=cell.ratio, trials=len(mine), planned=planned, psnr=psnr, gain=gain,
            ratio_achieved=scaled("ratio_achieved"), memory_ratio=scaled("memory_ratio"),
            t_pos_ms=scaled("t_pos_s", 1e3), sample_ms=scaled("sample_s", 1e3),
            reconstruct_s=scaled("reconstruct_s"), iterations=scaled("iterations"),
            metrics={k: mean(v) for k, v in metrics.items()},
            reference=grid is not None and cell.sampler.label == grid.label))
    return out


#: The per-cell columns a report shows: (attribute, heading, format); a column no cell has a value
#: for is left out (no PSNR for a sampling-only spec, no gain without a grid sampler).
CELL_COLUMNS = (
    ("psnr", "PSNR (dB)", "{:.2f}"), ("gain", "gain over grid (dB)", "{:+.2f}"),
    ("ratio_achieved", "achieved ratio", "{:.4f}"), ("memory_ratio", "memory ratio", "{:.4f}"),
    ("t_pos_ms", "t_pos (ms)", "{:.3f}"), ("sample_ms", "sampling (ms)", "{:.2f}"),
    ("reconstruct_s", "reconstruction (s)", "{:.3f}"), ("iterations", "iterations", "{:.0f}"),
)


def cell_columns(cells: Sequence[CellResult]) -> list[tuple[str, str, str]]:
    """The (key, heading, format) of every column that holds a value somewhere: the fixed ones of
    :data:`CELL_COLUMNS`, then each field metric present ("field:rmse_mm").

    Parameters
    ----------
    cells
        The cells of a table.

    Returns
    -------
    list of tuple
        ``(key, heading, format)`` per column.
    """
    columns = [c for c in CELL_COLUMNS if any(getattr(x, c[0]) is not None for x in cells)]
    present = {k for x in cells for k in x.metrics}
    columns += [(f"field:{k}", FIELD_METRIC_HEADINGS.get(k, k), "{:.3f}" if k.startswith("delta") else "{:.1f}")
                for k in FIELD_METRIC_KEYS if k in present]
    return columns


def cell_value(cell: CellResult, key: str) -> Any:
    """The value of column ``key`` (a :class:`CellResult` field, or "field:<metric>") of ``cell``.

    Parameters
    ----------
    cell
        One cell.
    key
        A column key of :func:`cell_columns`.

    Returns
    -------
    object
        The value, None where the cell has none.
    """
    return cell.metrics.get(key[6:]) if key.startswith("field:") else getattr(cell, key)


def shown_value(cell: CellResult, key: str, fmt: str) -> str:
    """A cell's value as the tables show it: "reference" for the grid's own gain, "N/A" where
    there is none.

    Parameters
    ----------
    cell
        One cell.
    key
        A column key of :func:`cell_columns`.
    fmt
        Its format (``"{:.2f}"``-style).

    Returns
    -------
    str
        The text of the table cell.
    """
    value = cell_value(cell, key)
    if value is not None:
        return fmt.format(value)
    return "reference" if key == "gain" and cell.reference else "N/A"


__all__ = ["CELL_COLUMNS", "FIELD_METRIC_HEADINGS", "FIELD_METRIC_KEYS", "UNKNOWN_WORDS", "CellResult",
           "baseline_sampler", "cell_columns", "cell_results", "cell_value", "group_rows", "mean_of_present",
           "shown_value", "trial_field_metrics"]
