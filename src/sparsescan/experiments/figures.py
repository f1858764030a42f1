"""Figures of the report (matplotlib, Agg backend): PSNR vs ratio, Fig. 11 gain bars, Fig. 7 /
Fig. 10-style pattern and reconstruction panels, and for an experiment that is no preset its
results per cell (PSNR, or the achieved ratio, against the budget; the gain over the grid).

Every file goes through :func:`sparsescan.experiments.report_paths.output_file`: its name is
built from a sanitised stem and checked to land inside the output folder."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..files import written_output
from .published import column_label, published_lookup
from .report_paths import image_labels, output_file, paper_image

if TYPE_CHECKING:  # the report imports this module: these are for the annotations only
    from .cells import CellResult
    from .report import ComparisonTable
    from .spec import ExperimentSpec


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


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
    images = [i for i, _ in table.rows() if not i.startswith("Average")]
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
    images = [i for i, m in table.rows() if m == "gain" and not i.startswith("Average")]
    columns = list(table.columns)
    fig, (ax, ax_mean) = plt.subplots(1, 2, figsize=(max(8, 0.45 * len(images) + 4), 3.6),
                                      gridspec_kw={"width_ratios": [max(3, len(images) / 4), 1]})
    width = 0.8 / len(columns)
    x = np.arange(len(images))
    for k, column in enumerate(columns):
        gains = [getattr(table.cell(i, "gain", column), "ours", None) for i in images]
        ax.bar(x + k * width, [np.nan if g is None else g for g in gains], width, label=column)
    ax.set_xticks(x + 0.4 - width / 2, images, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("PSNR gain (dB)")
    ax.axhline(0, color="black", lw=0.6)
    ax.legend(fontsize=7, ncol=len(columns))
    ax.set_title(f"4-NN square minus grid, per image (unknown={table.unknown})", fontsize=9)
    average = next(i for i, m in table.rows() if i.startswith("Average"))
    ours = [getattr(table.cell(average, "gain", c), "ours", None) for c in columns]
    paper = [getattr(table.cell(average, "gain", c), "published", None) for c in columns]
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


def spec_figures(out: Path, spec: ExperimentSpec, rows: Sequence[dict[str, Any]],
                 tables: Sequence[ComparisonTable], *, stem: str, cells: Sequence[CellResult] = ()) -> list[str]:
    """The figures of one spec: a preset's from its paper-layout ``tables`` (whose keys start with
    ``stem``), any other spec's from its per-cell results ``cells``.

    Parameters
    ----------
    out
        The report's folder.
    spec
        The experiment.
    rows
        Its finished trials.
    tables
        Its paper-layout tables (a preset's; none for another spec).
    stem
        The spec's file stem: every figure's name starts with it.
    cells
        Its per-cell results (used where there are no paper tables).

    Returns
    -------
    list of str
        The PNG files written.
    """
    preset = spec.metadata.get("preset")
    files = []
    for table in tables:
        if preset in ("table3", "table6"):
            xlabel = "target compression ratio χ (%)" if preset == "table6" else "sampling ratio ξ (%)"
            files.append(psnr_vs_ratio(output_file(out, f"{table.key}_psnr.png"), table, paper_table=table.table,
                                       xlabel=xlabel))
        elif preset == "fig11":
            files.append(fig11_bars(output_file(out, f"{table.key}_gain.png"), table))
            files.append(_fig11_psnr(output_file(out, f"{table.key}_psnr.png"), table))
    if not tables:
        for unknown in spec.unknown:
            mine = [c for c in cells if c.unknown == unknown]
            if any(c.psnr is not None or c.ratio_achieved is not None for c in mine):
                files.append(cells_figure(output_file(out, f"{stem}_{unknown}_psnr.png"), spec, mine, unknown))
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
    images = [i for i, m in table.rows() if m == "gain" and not i.startswith("Average")]
    fig, axes = plt.subplots(1, 2, figsize=(max(8, 0.5 * len(images) + 2), 3.4), sharey=True)
    x = np.arange(len(images))
    for ax, method, title in ((axes[0], "grid PSNR", "(a) grid"), (axes[1], "4-NN square PSNR", "(b) proposed")):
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


def _run_config(config: dict, seed: int):
    """Recompute one trial's pattern and reconstruction (the store keeps numbers, not images)."""
    from ..metrics import psnr
    from ..reconstruct import reconstruct
    from .trial import load_trial_scene, sample_for

    scene = load_trial_scene(config)
    acquisition = sample_for(config, scene, seed)
    depth, _ = reconstruct(acquisition, method=config["reconstructor"], **config["reconstructor_options"])
    truth = np.nan_to_num(scene.depth, nan=0.0)
    score = psnr(depth, truth, mask=scene.valid if config["unknown"] == "mask" else None)
    return scene, acquisition, depth, score


def _cell_config(spec, *, scene, sampler_label, ratio):
    from .spec_axes import Budget
    from .spec_grid import Cell

    sampler = next(s for s in spec.samplers if s.label == sampler_label)
    budget = Budget("xi", ratio)
    return spec.config_for(Cell(scene, spec.unknown[0], sampler, budget, spec.reconstructors[0], ratio))


def pattern_panels(out: Path, spec: ExperimentSpec, *, stem: str) -> list[str]:
    """Fig. 7 (from a fig8 spec: grid 10% and the three patterns with 5% added) or Fig. 10
    (from a fig11 spec: Aloe, Art, Moebius at 20%, truth / grid / proposed).

    The panels recompute the trials they show (with the spec's first seed).

    Parameters
    ----------
    out
        The report's folder.
    spec
        A fig8 or fig11 preset's spec (any other gives no panels).
    stem
        The spec's file stem.

    Returns
    -------
    list of str
        The PNG files written.
    """
    preset = spec.metadata.get("preset")
    image_label = image_labels(spec.scenes)
    plt = _pyplot()
    if preset == "fig8":
        scene = spec.scenes[0]
        pilot = float(spec.metadata.get("pilot_ratio", 0.1))
        labels = [s.label for s in spec.samplers]
        configs = [(labels[0], _cell_config(spec, scene=scene, sampler_label=labels[0], ratio=pilot))]
        configs += [(label, _cell_config(spec, scene=scene, sampler_label=label, ratio=round(pilot + 0.05, 4)))
                    for label in labels[1:]]
        fig, axes = plt.subplots(2, len(configs), figsize=(3.0 * len(configs), 5.2), squeeze=False)
        for column, (label, config) in enumerate(configs):
            scene_obj, acquisition, depth, score = _run_config(config, spec.seed)
            axes[0][column].imshow(acquisition.mask, cmap="gray_r", interpolation="nearest")
            axes[0][column].set_title(f"{label}\n{acquisition.ratio_achieved:.2%} sampled", fontsize=8)
            axes[1][column].imshow(depth, cmap="gray", vmin=0, vmax=1)
            axes[1][column].set_title(f"{config['reconstructor']}: {score:.2f} dB", fontsize=8)
        for ax in axes.ravel():
            ax.axis("off")
        fig.suptitle(_fit(f"Fig. 7-style patterns and reconstructions, {image_label[scene]} ({spec.name})", 90), fontsize=9)
        path = output_file(out, f"{stem}_fig7_panels.png")
    elif preset == "fig11":
        wanted = [s for s in image_label if paper_image(s) in ("Aloe", "Art", "Moebius")] or list(image_label)[:3]
        fig, axes = plt.subplots(3, len(wanted), figsize=(3.0 * len(wanted), 7.4), squeeze=False)
        grid_label, knn_label = spec.samplers[0].label, spec.samplers[1].label
        for column, scene in enumerate(wanted):
            grid = _cell_config(spec, scene=scene, sampler_label=grid_label, ratio=0.2)
            knn = _cell_config(spec, scene=scene, sampler_label=knn_label, ratio=0.2)
            scene_obj, _, grid_depth, grid_score = _run_config(grid, spec.seed)
            _, _, knn_depth, knn_score = _run_config(knn, spec.seed)
            axes[0][column].imshow(np.nan_to_num(scene_obj.depth), cmap="gray", vmin=0, vmax=1)
            axes[0][column].set_title(_fit(f"{image_label[scene]}: ground truth", 40), fontsize=8)
            axes[1][column].imshow(grid_depth, cmap="gray", vmin=0, vmax=1)
            axes[1][column].set_title(f"grid 20%: {grid_score:.2f} dB", fontsize=8)
            axes[2][column].imshow(knn_depth, cmap="gray", vmin=0, vmax=1)
            axes[2][column].set_title(f"4-NN square 20%: {knn_score:.2f} dB", fontsize=8)
        for ax in axes.ravel():
            ax.axis("off")
        fig.suptitle(_fit(f"Fig. 10-style comparison, {spec.reconstructors[0].method}, unknown={spec.unknown[0]} "
                          f"({spec.name})", 90), fontsize=9)
        path = output_file(out, f"{stem}_fig10_panels.png")
    else:
        return []
    fig.tight_layout()
    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=110)
    plt.close(fig)
    return [str(path)]


__all__ = ["cells_figure", "psnr_vs_ratio", "fig11_bars", "pattern_panels", "spec_figures", "column_label",
           "published_lookup"]
