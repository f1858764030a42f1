"""How the report shows a preset, declared by the preset itself (:data:`sparsescan.experiments.presets.PRESET_REPORTS`):
the sampler its gains are measured against, the figures drawn from its paper-layout tables, and
its pattern panels (figures of a few trials recomputed from the store's configs and seeds).

The report reads these records and nothing else about a preset: no module of the report tests a
preset's or a sampler's name.
"""

from __future__ import annotations

from dataclasses import dataclass

#: The figures a preset's paper-layout tables can be drawn as: PSNR against the budget per image
#: and method (Tables III, VI); Fig. 11(c)'s gain bars; Fig. 11(a)-(b)'s PSNR per image of the
#: baseline and the proposed sampler.
PLOT_KINDS = ("psnr_vs_budget", "gain_bars", "psnr_per_image")
#: How a panel figure is laid out: ``by_trial``, one image, a column per trial (its pattern above
#: its reconstruction, Fig. 7); ``by_image``, a column per image (its ground truth above each
#: trial's reconstruction, Fig. 10).
PANEL_ARRANGEMENTS = ("by_trial", "by_image")


@dataclass(frozen=True)
class PanelTrial:
    """One trial a panel figure recomputes: the spec's sampler of label ``sampler`` at sampling
    ratio ``ratio`` (with the spec's first reconstructor, convention and seed); ``caption`` names it
    in the tiles (default: the label)."""

    sampler: str
    ratio: float
    caption: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.sampler, str) or not self.sampler:
            raise ValueError(f"PanelTrial sampler must be a sampler label; got {self.sampler!r}")
        if isinstance(self.ratio, bool) or not isinstance(self.ratio, float) or not 0.0 < self.ratio < 1.0:
            raise ValueError(f"PanelTrial ratio must be a float in (0, 1); got {self.ratio!r}")
        object.__setattr__(self, "caption", self.caption or self.sampler)


@dataclass(frozen=True)
class PatternPanels:
    """A figure of recomputed trials (the store keeps numbers, not images).

    ``figure`` names the file (``<stem>_<figure>_panels.png``); ``title`` heads it; ``arrangement``
    is one of :data:`PANEL_ARRANGEMENTS`; ``trials`` are recomputed on the scenes whose paper image
    is one of ``images``, or, where the spec holds none of them, on its first ``count`` scenes.
    """

    figure: str
    title: str
    arrangement: str
    trials: tuple[PanelTrial, ...]
    images: tuple[str, ...] = ()
    count: int = 1

    def __post_init__(self) -> None:
        if self.arrangement not in PANEL_ARRANGEMENTS:
            raise ValueError(f"PatternPanels arrangement must be one of {PANEL_ARRANGEMENTS}; got {self.arrangement!r}")
        if not self.trials or not all(isinstance(t, PanelTrial) for t in self.trials):
            raise ValueError("PatternPanels trials must be a non-empty tuple of PanelTrial")
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise ValueError(f"PatternPanels count must be an integer >= 1; got {self.count!r}")


@dataclass(frozen=True)
class PresetReport:
    """What the report needs to know of a preset beyond its spec.

    ``baseline`` is the label of the sampler every gain is measured against (None: the preset
    has no gains); ``plots`` the figures drawn from each of its paper-layout tables, in order (of
    :data:`PLOT_KINDS`), with ``budget_axis`` the x label of a ``psnr_vs_budget`` plot;
    ``panels`` its pattern panels.
    """

    baseline: str | None = None
    plots: tuple[str, ...] = ()
    budget_axis: str = "ratio (%)"
    panels: tuple[PatternPanels, ...] = ()

    def __post_init__(self) -> None:
        unknown = [p for p in self.plots if p not in PLOT_KINDS]
        if unknown:
            raise ValueError(f"PresetReport plots must be of {PLOT_KINDS}; got {unknown}")


__all__ = ["PANEL_ARRANGEMENTS", "PLOT_KINDS", "PanelTrial", "PatternPanels", "PresetReport"]
