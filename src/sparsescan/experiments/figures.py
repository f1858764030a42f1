"""Figures of the report (matplotlib, Agg backend), a renderer of the report model
(:mod:`sparsescan.experiments.report_model`): PSNR vs ratio, Fig. 11 gain bars, the pattern
panels recomputed by :mod:`sparsescan.experiments.pattern_panels` (Fig. 7 / Fig. 10 style), and
for an experiment that is no preset its results per cell (PSNR, or the achieved ratio, against
the budget; the gain over the baseline). Which figures a preset's tables get is its declaration's
(:class:`~sparsescan.experiments.preset_report.PresetReport` ``plots``); nothing here runs a trial.

Every file goes through :func:`sparsescan.experiments.report_paths.output_file`: its name is
built from a sanitised stem and checked to land inside the output folder."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..extras import import_extra
from ..files import written_output
from .cells import CellResult
from .comparison import ComparisonTable
from .paper_layout import FIG11_GAIN_ROW, FIG11_GRID_ROW, FIG11_PROPOSED_ROW
from .published import column_label, published_lookup
from .report_model import PanelFigure, SpecReport
from .report_paths import output_file
from .spec_grid import ExperimentSpec


def _pyplot():
    import_extra("matplotlib", purpose="drawing the report's figures").use("Agg", force=False)
    return import_extra("matplotlib.pyplot", purpose="drawing the report's figures")


def _grid_shape(count: int) -> tuple[int, int]:
    cols = min(count, 6 if count > 9 else 3)
    return math.ceil(count / cols), cols


def psnr_vs_ratio(path: Path, table: ComparisonTable, *, paper_table: str | None, xlabel: str = "ratio (%)") -> str:
    """One panel per image: PSNR vs ratio per method; the paper's values dashed where published.

    Parameters
    ----------
    path
        The PNG to write.
    table
        A paper-layout table of PSNR per image, method and ratio.
    paper_table
        The published table to draw dashed (None: ours only).
    xlabel
        The x axis' label.

    Returns
    -------
    str
        The path of the PNG written.
    """
    plt = _pyplot()
    images = [i for i, _ in table.rows() if not table.is_summary(i)]
    images = list(dict.fromkeys(images))
    methods = list(dict.fromkeys(m for _, m in table.rows()))
    rows, cols = _grid_shape(len(images))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False, sharex=True)
    xs = [float(c.rstrip("%")) for c in table.columns]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, image in enumerate(images):
        ax = axes[index // cols][index % cols]
        for m_index, method in enumerate(methods):
            colour = colours[m_index % len(colours)]
            ours = [getattr(table.cell(image, method, c), "ours", None) for c in table.columns]
            paper = [getattr(table.cell(image, method, c), "published", None) for c in table.columns]
            ax.plot(xs, [np.nan if v is None else v for v in ours], "o-", color=colour, label=method, ms=3)
            if paper_table and any(v is not None for v in paper):
                ax.plot(xs, [np.nan if v is None else v for v in paper], "x--", color=colour, alpha=0.6, ms=3)
        ax.set_title(_fit(image, 34), fontsize=9)
        ax.grid(alpha=0.3)
    for index in range(len(images), rows * cols):
        axes[index // cols][index % cols].axis("off")
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    for row in axes:
        row[0].set_ylabel("PSNR (dB)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.suptitle(_fit(f"{table.title}; unknown={table.unknown}; solid: ours, dashed: paper", 110), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.88))
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.95), ncol=min(len(labels), 6),
               fontsize=8, frameon=False)
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return str(path)


def fig11_bars(path: Path, table: ComparisonTable) -> str:
    """Fig. 11(c)-style: per-image PSNR gain bars per ratio, and the average gain beside the paper's.

    Parameters
    ----------
    path
        The PNG to write.
    table
        The fig11 preset's gain table.

    Returns
    -------
    str
        The path of the PNG written.
    """
    plt = _pyplot()
    images = [i for i, m in table.rows() if m == FIG11_GAIN_ROW and not table.is_summary(i)]
    columns = list(table.columns)
    fig, (ax, ax_mean) = plt.subplots(1, 2, figsize=(max(8, 0.45 * len(images) + 4), 3.6),
                                      gridspec_kw={"width_ratios": [max(3, len(images) / 4), 1]})
    width = 0.8 / len(columns)
    x = np.arange(len(images))
    for k, column in enumerate(columns):
        gains = [getattr(table.cell(i, FIG11_GAIN_ROW, column), "ours", None) for i in images]
        ax.bar(x + k * width, [np.nan if g is None else g for g in gains], width, label=column)
    ax.set_xticks(x + 0.4 - width / 2, images, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("PSNR gain (dB)")
    ax.axhline(0, color="black", lw=0.6)
    ax.legend(fontsize=7, ncol=len(columns))
    ax.set_title(f"4-NN square minus grid, per image (unknown={table.unknown})", fontsize=9)
    average = next(i for i, m in table.rows() if table.is_summary(i))
    ours = [getattr(table.cell(average, FIG11_GAIN_ROW, c), "ours", None) for c in columns]
    paper = [getattr(table.cell(average, FIG11_GAIN_ROW, c), "published", None) for c in columns]
    xm = np.arange(len(columns))
    ax_mean.bar(xm - 0.2, [np.nan if v is None else v for v in ours], 0.4, label="ours")
    ax_mean.bar(xm + 0.2, [np.nan if v is None else v for v in paper], 0.4, label="paper")
    ax_mean.set_xticks(xm, columns, fontsize=7)
    ax_mean.set_title("average gain", fontsize=9)
    ax_mean.legend(fontsize=7)
    fig.tight_layout()
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return str(path)


def spec_figures(out: Path, report: SpecReport) -> list[str]:
    """The figures of one spec: a preset's from its paper-layout tables, as its declaration's
    ``plots`` say, any other spec's from its results per cell.

    Parameters
    ----------
    out
        The report's folder.
    report
        The spec's part of the report model.

    Returns
    -------
    list of str
        The PNG files written (every name starts with the spec's stem).
    """
    files = []
    if report.preset and report.declaration is not None:
        for table in report.tables:
            for plot in report.declaration.plots:
                if plot == "psnr_vs_budget":
                    files.append(psnr_vs_ratio(output_file(out, f"{table.key}_psnr.png"), table,
                                               paper_table=table.table, xlabel=report.declaration.budget_axis))
                elif plot == "gain_bars":
                    files.append(fig11_bars(output_file(out, f"{table.key}_gain.png"), table))
                else:  # "psnr_per_image"
                    files.append(_fig11_psnr(output_file(out, f"{table.key}_psnr.png"), table))
    if not report.preset:
        for unknown in report.spec.unknown:
            mine = [c for c in report.cells if c.unknown == unknown]
            if any(c.psnr is not None or c.ratio_achieved is not None for c in mine):
                files.append(cells_figure(output_file(out, f"{report.stem}_{unknown}_psnr.png"), report.spec, mine,
                                          unknown))
    return files


def cells_figure(path: Path, spec: ExperimentSpec, cells: Sequence[CellResult], unknown: str) -> str:
    """One panel per image: PSNR against the budget, a line per sampler + reconstructor (the
    achieved ratio where no trial reconstructs); beside it, where the spec has a grid sampler, the
    mean gain over the grid per budget.

    Parameters
    ----------
    path
        The PNG to write.
    spec
        The experiment.
    cells
        Its per-cell results under one unknown-pixel convention.
    unknown
        That convention.

    Returns
    -------
    str
        The path of the PNG written.
    """
    plt = _pyplot()
    images = list(dict.fromkeys(c.image for c in cells))
    series = list(dict.fromkeys((c.sampler, c.reconstructor) for c in cells))
    by_psnr = any(c.psnr is not None for c in cells)
    gains = [c for c in cells if c.gain is not None]
    kinds = sorted({c.budget_kind for c in cells})
    panels = len(images) + (1 if gains else 0)
    rows, cols = _grid_shape(panels)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows + 0.6), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    xlabel = f"budget {' / '.join('ξ' if k == 'xi' else 'χ' for k in kinds)} (%)"
    for index, image in enumerate(images):
        ax = axes[index // cols][index % cols]
        for s_index, (sampler, reconstructor) in enumerate(series):
            mine = sorted((c for c in cells if c.image == image and (c.sampler, c.reconstructor) == (sampler, reconstructor)),
                          key=lambda c: c.budget_value)
            values = [c.psnr if by_psnr else (None if c.ratio_achieved is None else 100 * c.ratio_achieved) for c in mine]
            label = sampler if len({r for _, r in series}) == 1 else f"{sampler} + {reconstructor}"
            ax.plot([100 * c.budget_value for c in mine], [np.nan if v is None else v for v in values], "o-",
                    color=colours[s_index % len(colours)], ms=3, label=label)
        ax.set_title(_fit(image, 34), fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel("PSNR (dB)" if by_psnr else "achieved ratio (%)", fontsize=8)
        ax.grid(alpha=0.3)
    if gains:
        ax = axes[len(images) // cols][len(images) % cols]
        budgets = sorted({c.budget_value for c in gains})
        labels = list(dict.fromkeys((c.sampler, c.reconstructor) for c in gains))
        width = 0.8 / len(labels)
        for g_index, key in enumerate(labels):
            means = []
            for budget in budgets:
                cell_gains: list[float] = []
                for c in gains:
                    if c.gain is not None and (c.sampler, c.reconstructor) == key and c.budget_value == budget:
                        cell_gains.append(c.gain)
                means.append(float(np.mean(cell_gains)) if cell_gains else np.nan)
            ax.bar(np.arange(len(budgets)) + g_index * width, means, width,
                   color=colours[series.index(key) % len(colours)], label=key[0])
        ax.set_xticks(np.arange(len(budgets)) + 0.4 - width / 2, [f"{100 * b:g}" for b in budgets], fontsize=8)
        ax.axhline(0, color="black", lw=0.6)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel("gain over grid (dB)", fontsize=8)
        ax.set_title(f"mean over {len(images)} image(s)", fontsize=9)
    for index in range(panels, rows * cols):
        axes[index // cols][index % cols].axis("off")
    handles, legend = axes[0][0].get_legend_handles_labels()
    fig.suptitle(_fit(f"{spec.name}: {'PSNR' if by_psnr else 'achieved ratio'} per cell; unknown={unknown}", 90),
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.86 if rows == 1 else 0.92))
    fig.legend(handles, legend, loc="upper center", bbox_to_anchor=(0.5, 0.93 if rows == 1 else 0.965),
               ncol=min(len(legend), 4), fontsize=7, frameon=False)
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return str(path)


def _fit(text: str, width: int) -> str:
    """A title that fits: cut in the middle (where a long path's least telling part is)."""
    text = str(text)
    if len(text) <= width:
        return text
    keep = (width - 1) // 2
    return text[:keep] + "…" + text[-(width - 1 - keep):]


def _fig11_psnr(path: Path, table) -> str:
    """Fig. 11(a)-(b): PSNR per image and ratio for the grid and the proposed sampling."""
    plt = _pyplot()
    images = [i for i, m in table.rows() if m == FIG11_GAIN_ROW and not table.is_summary(i)]
    fig, axes = plt.subplots(1, 2, figsize=(max(8, 0.5 * len(images) + 2), 3.4), sharey=True)
    x = np.arange(len(images))
    for ax, method, title in ((axes[0], FIG11_GRID_ROW, "(a) grid"), (axes[1], FIG11_PROPOSED_ROW, "(b) proposed")):
        for column in table.columns:
            values = [getattr(table.cell(i, method, column), "ours", None) for i in images]
            ax.plot(x, [np.nan if v is None else v for v in values], "o-", ms=3, label=column)
        ax.set_xticks(x, images, rotation=60, ha="right", fontsize=7)
        ax.set_title(f"{title}, unknown={table.unknown}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("PSNR (dB)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return str(path)


# ------------------------------------------------------------------------------------ panels


def panel_figures(out: Path, report: SpecReport) -> list[str]:
    """Draw the spec's pattern panels (recomputed into the model beforehand) into ``out``, one
    ``<stem>_<figure>_panels.png`` each, and return their paths (none where the model holds none)."""
    return [draw_panels(output_file(out, f"{report.stem}_{panels.figure}_panels.png"), panels)
            for panels in report.panels]


def draw_panels(path: Path, panels: PanelFigure) -> str:
    """A panel figure: its tiles row by row, patterns black on white, depth maps grey over [0, 1].

    Parameters
    ----------
    path
        The PNG to write.
    panels
        The recomputed panels.

    Returns
    -------
    str
        The path of the PNG written.
    """
    plt = _pyplot()
    rows, cols = len(panels.tiles), len(panels.tiles[0])
    # 2.2 in a row and 0.8 in for the title: Fig. 7's two rows in 5.2 in, Fig. 10's three in 7.4 in.
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 2.2 * rows + 0.8), squeeze=False)
    for row, tiles in enumerate(panels.tiles):
        for column, tile in enumerate(tiles):
            ax = axes[row][column]
            if tile.kind == "pattern":
                ax.imshow(tile.values, cmap="gray_r", interpolation="nearest")
            else:
                ax.imshow(tile.values, cmap="gray", vmin=0, vmax=1)
            ax.set_title(_fit(tile.title, 40), fontsize=8)
    for ax in axes.ravel():
        ax.axis("off")
    fig.suptitle(_fit(panels.title, 90), fontsize=9)
    fig.tight_layout()
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return str(path)


__all__ = ["cells_figure", "draw_panels", "fig11_bars", "panel_figures", "psnr_vs_ratio", "spec_figures",
           "column_label", "published_lookup"]
