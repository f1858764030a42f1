"""The figures of `sparsescan run -o` (with or without --heldout) and `sparsescan sample -o`.

A sampling pattern drawn one dot per sample is unreadable once a sample is smaller than a few
screen pixels (a full Middlebury or KITTI frame holds tens of thousands of them, and dots of less
than a pixel alias into noise). The pattern panel therefore switches, at that scale, to the share
of sampled pixels in a moving window -- where the refinement went is what a pattern shows -- and adds a
zoomed inset of the densest refinement, drawn one dot per sample. Wide scenes (a range image is
about 8 times wider than high) stack their panels instead of shrinking them side by side, and
titles are wrapped to their panel's width.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Mapping
from pathlib import PurePath
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # matplotlib and the library are imported when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..acquisition import Acquisition
    from ..scene import Scene

#: Dots are drawn when a sample covers at least this many screen pixels across; else density.
MIN_DOT_SCREEN_PIXELS = 4.0
#: The density window spans at least this many screen pixels across (and 4 image pixels).
MIN_BLOCK_SCREEN_PIXELS = 8.0
#: Image aspect (W / H) from which panels are stacked one per row.
WIDE_ASPECT = 2.0
DPI = 110
TITLE_FONT_SIZE = 10.0

PILOT_COLOUR = (0.1, 0.35, 1.0, 1.0)
REFINEMENT_COLOUR = (1.0, 0.15, 0.1, 1.0)
NO_RETURN_COLOUR = (0.0, 0.0, 0.0, 1.0)


def pattern_rgba(acquisition: Acquisition) -> np.ndarray:
    """An RGBA overlay: pilot samples blue, refinement samples red, no-returns black."""
    overlay = np.zeros(acquisition.shape + (4,))
    flat = overlay.reshape(-1, 4)
    colours = {"pilot": PILOT_COLOUR}
    for stage in acquisition.stages:
        flat[stage.indices] = colours.get(stage.name, REFINEMENT_COLOUR)
    flat[acquisition.indices[~acquisition.returned]] = NO_RETURN_COLOUR
    return overlay


def readable_scene_name(scene: Scene) -> str:
    """The scene's name for a reader (:func:`sparsescan.data.source.readable_name`): "Aloe
    (Middlebury 2006)", "KITTI 000000, range image", "synthetic planes (seed 2, n_planes 4)", a
    file's stem, rather than the raw query string."""
    from ..data.source import readable_name

    return readable_name(str(scene.name))


def _wrapped(text: str, width_in: float, font_size: float = TITLE_FONT_SIZE) -> str:
    """``text`` wrapped to lines that fit ``width_in`` inches (an average glyph is ~0.55 em)."""
    characters = max(12, int(width_in * 72.0 / (0.55 * font_size)))
    return textwrap.fill(text, width=characters, break_on_hyphens=False)


def _layout(shape, panels: int):
    """(rows, columns, figure size in inches, panel width in inches) for ``panels`` image panels
    of an (H, W) image: stacked when wide, in rows of two otherwise."""
    height, width = shape
    aspect = width / height
    columns = 1 if aspect >= WIDE_ASPECT or panels == 1 else 2
    rows = math.ceil(panels / columns)
    panel_width = 11.0 if columns == 1 else 5.2
    panel_height = panel_width / aspect
    title_and_margin = 0.9
    figure = (columns * (panel_width + 1.3), rows * (panel_height + title_and_margin))
    return rows, columns, figure, panel_width


def _blank_axes(axes) -> None:
    for ax in np.ravel(axes):
        ax.set_xticks([])
        ax.set_yticks([])


def _focus(acquisition) -> tuple[np.ndarray, str]:
    """The samples whose placement the density shows, and their name: the refinement when there is
    a pilot beside it (a pilot grid is uniform: its density says nothing), else every sample."""
    refined = np.zeros(acquisition.size, dtype=bool)
    for stage in acquisition.stages:
        if stage.name != "pilot":
            refined[stage.indices] = True
    if refined.any() and acquisition.pilot_samples:
        return refined.reshape(acquisition.shape), "refinement"
    return acquisition.mask, "samples"


def _local_share(mask: np.ndarray, window: int) -> np.ndarray:
    """The share of True pixels in the ``window`` x ``window`` window around each pixel (at the
    border, of the pixels the window holds). A moving window, not blocks: blocks beat against the
    period of a pilot grid into a plaid."""
    from scipy.ndimage import uniform_filter

    counted = uniform_filter(np.ones(mask.shape), size=window, mode="constant")
    return uniform_filter(mask.astype(np.float64), size=window, mode="constant") / counted


def pattern_panel(ax: Axes, scene: Scene, acquisition: Acquisition, *, panel_width_px: float) -> str:
    """Draw ``acquisition``'s pattern over ``scene`` on ``ax``; returns how it was drawn ("dots"
    or "density"), for the title. ``panel_width_px`` is the panel's width on the saved image."""
    height, width = acquisition.shape
    screen_per_pixel = panel_width_px / width
    ax.imshow(scene.depth, cmap="gray", vmin=0, vmax=1, alpha=0.35, interpolation="nearest")
    if screen_per_pixel >= MIN_DOT_SCREEN_PIXELS:
        ax.imshow(pattern_rgba(acquisition), interpolation="nearest")
        return "dots"
    window = max(4, math.ceil(MIN_BLOCK_SCREEN_PIXELS / screen_per_pixel))
    focus, what = _focus(acquisition)
    share = _local_share(focus, window)
    image = ax.imshow(share, cmap="magma", vmin=0.0, vmax=max(float(share.max()), 1e-12), interpolation="nearest")
    colourbar = ax.figure.colorbar(image, ax=ax, shrink=0.8, pad=0.01)
    colourbar.set_label(f"{what}: share of pixels sampled ({window}x{window} window)")
    _zoomed_inset(ax, scene, acquisition, focus, screen_per_pixel=screen_per_pixel)
    return "density"


def _zoomed_inset(ax, scene, acquisition, focus, *, screen_per_pixel: float) -> None:
    """A corner inset, one dot per sample, of the window holding the most ``focus`` pixels."""
    height, width = acquisition.shape
    # Inset side: a third of the panel's width, at most 90 % of its height (screen pixels); the
    # window it shows is small enough for every sample to span MIN_DOT_SCREEN_PIXELS there.
    panel_width_px = screen_per_pixel * width
    panel_height_px = screen_per_pixel * height
    inset_px = min(panel_width_px / 3.0, 0.9 * panel_height_px)
    side = int(max(8, min(height, width, inset_px // MIN_DOT_SCREEN_PIXELS)))
    share = _local_share(focus, side)
    centre_row, centre_col = np.unravel_index(int(np.argmax(share)), share.shape)
    row0 = int(np.clip(centre_row - side // 2, 0, height - side))
    col0 = int(np.clip(centre_col - side // 2, 0, width - side))
    # The inset sits in the corner away from the window, so it never hides what it magnifies.
    left = col0 + side / 2 > width / 2
    size_w, size_h = inset_px / panel_width_px, inset_px / panel_height_px
    inset = ax.inset_axes([0.01 if left else 0.99 - size_w, 0.99 - size_h, size_w, size_h])
    inset.imshow(scene.depth, cmap="gray", vmin=0, vmax=1, alpha=0.35, interpolation="nearest")
    inset.imshow(pattern_rgba(acquisition), interpolation="nearest")
    inset.set_xlim(col0 - 0.5, col0 + side - 0.5)
    inset.set_ylim(row0 + side - 0.5, row0 - 0.5)
    inset.set_xticks([])
    inset.set_yticks([])
    for spine in inset.spines.values():
        spine.set_edgecolor("white")
        spine.set_linewidth(1.5)
    ax.indicate_inset_zoom(inset, edgecolor="white", alpha=0.9)


def _stage_words(acquisition) -> str:
    return (f"{acquisition.pilot_samples} pilot (blue) + {acquisition.refined_samples} refinement (red)"
            + (f", {int((~acquisition.returned).sum())} no-return (black)" if (~acquisition.returned).any() else ""))


def _pattern_title(acquisition, drawn: str) -> str:
    words = f"{acquisition.sampler}, xi={acquisition.ratio_achieved:.3f}: {_stage_words(acquisition)}"
    if drawn == "density":
        words += "; colour: where they are densest; inset: one dot per sample there"
    return words


def _enlarged(values: np.ndarray, known: np.ndarray, screen_per_pixel: float) -> tuple[np.ndarray, int]:
    """``values`` with each known pixel drawn ``2 r + 1`` pixels wide (unknown pixels within r take
    the nearest known value) when the known pixels are sparse -- a projected scan fills a few per
    cent of the camera plane, and one-pixel dots at screen scale are invisible -- and r (0: as is)."""
    if known.mean() >= 0.5 or screen_per_pixel >= MIN_DOT_SCREEN_PIXELS:
        return values, 0
    from scipy.ndimage import distance_transform_edt

    radius = max(1, math.ceil(2.0 / screen_per_pixel))
    distance, (rows, cols) = distance_transform_edt(~known, return_indices=True)
    shown = np.where(distance <= radius, values[rows, cols], np.nan)
    return shown, radius


def _enlarged_words(radius: int) -> str:
    return f"; each known pixel drawn {2 * radius + 1} pixels wide" if radius else ""


def _truth_panel(fig, ax, scene, title_width, screen_per_pixel):
    unit_range = scene.to_original(np.array([0.0, 1.0]))
    shown, radius = _enlarged(scene.to_original(scene.depth), scene.valid, screen_per_pixel)
    image = ax.imshow(shown, cmap="viridis", vmin=float(unit_range.min()), vmax=float(unit_range.max()),
                      interpolation="nearest")
    fig.colorbar(image, ax=ax, shrink=0.8, pad=0.01, label=scene.unit)
    known = f", {scene.valid.mean():.1%} known" if not scene.valid.all() else ""
    ax.set_title(_wrapped(f"{readable_scene_name(scene)}: truth ({scene.shape[0]}x{scene.shape[1]}{known}"
                          f"{_enlarged_words(radius)})", title_width), fontsize=TITLE_FONT_SIZE)


def _truth_and_pattern(scene: Scene, acquisition: Acquisition, panels: int) -> tuple[Figure, Any, float, float]:
    """A figure of ``panels`` panels whose first two are the truth and the pattern: the figure, its
    axes, a panel's width (inches) and its drawn width (pixels)."""
    rows, columns, size, panel_width = _layout(scene.shape, panels)
    fig = _new_figure(size)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    panel_width_px = 0.9 * panel_width * DPI
    _truth_panel(fig, axes[0], scene, panel_width, panel_width_px / scene.shape[1])
    drawn = pattern_panel(axes[1], scene, acquisition, panel_width_px=panel_width_px)
    axes[1].set_title(_wrapped(_pattern_title(acquisition, drawn), panel_width), fontsize=TITLE_FONT_SIZE)
    return fig, axes, panel_width, panel_width_px


def pattern_figure(scene: Scene, acquisition: Acquisition) -> Figure:
    """The figure of `sample -o`: truth | pattern (a matplotlib Figure, Agg)."""
    fig, axes, _, _ = _truth_and_pattern(scene, acquisition, 2)
    _blank_axes(axes)
    return _settled(fig)


def run_figure(scene: Scene, acquisition: Acquisition, depth: np.ndarray, record: Mapping[str, Any]) -> Figure:
    """The figure of `run -o`: truth | pattern | reconstruction | error (a matplotlib Figure)."""
    fig, axes, panel_width, panel_width_px = _truth_and_pattern(scene, acquisition, 4)
    unit_range = scene.to_original(np.array([0.0, 1.0]))
    image = axes[2].imshow(scene.to_original(depth), cmap="viridis", vmin=float(unit_range.min()),
                           vmax=float(unit_range.max()), interpolation="nearest")
    fig.colorbar(image, ax=axes[2], shrink=0.8, pad=0.01, label=scene.unit)
    axes[2].set_title(_wrapped(f"{record['reconstructor']}: PSNR {record['psnr_db']:.2f} dB in "
                               f"{record['reconstruct_s']:.2f} s", panel_width), fontsize=TITLE_FONT_SIZE)
    error = np.where(scene.valid, np.abs(depth - np.nan_to_num(scene.depth)) * scene.unit_scale, np.nan)
    top = float(np.nanpercentile(error, 99.5)) if np.isfinite(error).any() else 0.0
    shown, radius = _enlarged(error, scene.valid, panel_width_px / scene.shape[1])
    image = axes[3].imshow(shown, cmap="magma", vmin=0, vmax=max(top, 1e-12), interpolation="nearest")
    fig.colorbar(image, ax=axes[3], shrink=0.8, pad=0.01, label=f"|error| ({scene.unit})")
    axes[3].set_title(_wrapped(f"|error| over {int(scene.valid.sum())} known pixels: RMSE {record['rmse']:.3g} "
                               f"{scene.unit}{_enlarged_words(radius)}", panel_width), fontsize=TITLE_FONT_SIZE)
    for ax in axes[4:]:
        ax.set_visible(False)
    _blank_axes(axes)
    return _settled(fig)


def heldout_figure(scene: Scene, heldout: np.ndarray, depth: np.ndarray, record: Mapping[str, Any]) -> Figure:
    """The figure of `run --heldout -o`: the scan | its input and held-out returns |
    reconstruction | error on the held-out returns (a matplotlib Figure)."""
    from matplotlib.colors import ListedColormap

    rows, columns, size, panel_width = _layout(scene.shape, 4)
    fig = _new_figure(size)
    axes = fig.subplots(rows, columns, squeeze=False).ravel()
    panel_width_px = 0.9 * panel_width * DPI
    screen_per_pixel = panel_width_px / scene.shape[1]
    _truth_panel(fig, axes[0], scene, panel_width, screen_per_pixel)
    returns = scene.valid
    split = np.where(heldout, 1.0, np.where(returns, 0.0, np.nan))
    shown, radius = _enlarged(split, returns, screen_per_pixel)
    axes[1].imshow(shown, cmap=ListedColormap([PILOT_COLOUR, REFINEMENT_COLOUR]), vmin=0, vmax=1,
                   interpolation="nearest")
    axes[1].set_title(_wrapped(f"{record['input_returns']} input returns (blue), {record['heldout_returns']} "
                               f"held out (red){_enlarged_words(radius)}", panel_width), fontsize=TITLE_FONT_SIZE)
    unit_range = scene.to_original(np.array([0.0, 1.0]))
    image = axes[2].imshow(scene.to_original(depth), cmap="viridis", vmin=float(unit_range.min()),
                           vmax=float(unit_range.max()), interpolation="nearest")
    fig.colorbar(image, ax=axes[2], shrink=0.8, pad=0.01, label=scene.unit)
    axes[2].set_title(_wrapped(f"{record['reconstructor']} from the input returns in {record['reconstruct_s']:.2f} s",
                               panel_width), fontsize=TITLE_FONT_SIZE)
    error = np.where(heldout, np.abs(depth - np.nan_to_num(scene.depth)) * scene.unit_scale, np.nan)
    shown, radius = _enlarged(error, heldout, screen_per_pixel)
    image = axes[3].imshow(shown, cmap="magma", vmin=0, vmax=max(float(np.nanpercentile(error, 99.5)), 1e-12),
                           interpolation="nearest")
    fig.colorbar(image, ax=axes[3], shrink=0.8, pad=0.01, label=f"|error| ({scene.unit})")
    axes[3].set_title(_wrapped(f"|error| on the {record['heldout_returns']} held-out returns: RMSE "
                               f"{record['rmse_mm']:.0f} mm, MAE {record['mae_mm']:.0f} mm{_enlarged_words(radius)}",
                               panel_width), fontsize=TITLE_FONT_SIZE)
    _blank_axes(axes)
    return _settled(fig)


def _new_figure(size):
    """A figure on its own Agg canvas: no pyplot, so no global backend or figure registry."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _settled(fig):
    """``fig`` with its constrained layout run once ahead of the save: a title wrapped to several
    lines is measured only after the first layout pass, which leaves it outside the figure."""
    fig.draw_without_rendering()
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> None:
    """Write ``fig`` as a PNG by :func:`sparsescan.files.written_output` (OSError when the file
    cannot be written)."""
    from ..files import written_output

    with written_output(path) as scratch:
        fig.savefig(scratch, dpi=DPI)


def save_pattern_figure(scene: Scene, acquisition: Acquisition, path: str | os.PathLike[str]) -> None:
    """Write the figure of `sample -o` (see :func:`pattern_figure`) to ``path``."""
    save_figure(pattern_figure(scene, acquisition), path)


def save_run_figure(scene: Scene, acquisition: Acquisition, depth: np.ndarray, record: Mapping[str, Any],
                    path: str | os.PathLike[str]) -> None:
    """Write the figure of `run -o` (see :func:`run_figure`) to ``path``."""
    save_figure(run_figure(scene, acquisition, depth, record), path)


def save_heldout_figure(scene: Scene, heldout: np.ndarray, depth: np.ndarray, record: Mapping[str, Any],
                        path: str | os.PathLike[str]) -> None:
    """Write the figure of `run --heldout -o` (see :func:`heldout_figure`) to ``path``."""
    save_figure(heldout_figure(scene, heldout, depth, record), path)


__all__ = ["pattern_rgba", "readable_scene_name", "pattern_panel", "pattern_figure", "run_figure", "heldout_figure",
           "save_figure", "save_pattern_figure", "save_run_figure", "save_heldout_figure"]
