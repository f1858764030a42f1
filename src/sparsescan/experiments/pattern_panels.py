"""The report's pattern panels, recomputed: the store keeps numbers, not images, so the trials a
preset's panels show (its :class:`~sparsescan.experiments.preset_report.PatternPanels`) are run
again from their configs and the spec's first seed, and their patterns, reconstructions and
ground truths are put into the report model as :class:`~sparsescan.experiments.report_model.PanelFigure`.

This step runs samplers and reconstructors (a while for whole images); drawing the panels is the
figures renderer's (:func:`sparsescan.experiments.figures.panel_figures`), which computes nothing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .preset_report import PanelTrial, PatternPanels
from .report_model import PanelFigure, PanelTile, Report, SpecReport
from .report_paths import image_labels, paper_image
from .spec_axes import Budget
from .spec_grid import Cell, ExperimentSpec


def recompute_panels(report: Report, *, progress: Callable[[str], None] | None = None) -> Report:
    """``report`` with the pattern panels of every spec shown in a preset's layout whose preset
    declares some.

    Parameters
    ----------
    report
        The model (:func:`sparsescan.experiments.report_model.read_report`).
    progress
        ``progress(message)``, called before each spec's panels (and for a panel left out).

    Returns
    -------
    Report
        The same model, its specs' ``panels`` filled in.
    """
    say = progress or (lambda message: None)
    specs = []
    for spec_report in report.specs:
        declared = spec_report.declaration.panels if spec_report.declaration is not None else ()
        if declared:
            say(f"pattern panels of {spec_report.spec.name} (recomputing a few trials)")
            figures = []
            for panels in declared:
                missing = sorted({t.sampler for t in panels.trials} - {s.label for s in spec_report.spec.samplers})
                if missing:
                    say(f"pattern panels {panels.figure} of {spec_report.spec.name} left out: the spec has no "
                        f"sampler labelled {', '.join(map(repr, missing))}")
                    continue
                figures.append(panel_figure(spec_report, panels))
            spec_report = dataclasses.replace(spec_report, panels=tuple(figures))
        specs.append(spec_report)
    return dataclasses.replace(report, specs=tuple(specs))


def panel_figure(spec_report: SpecReport, panels: PatternPanels) -> PanelFigure:
    """One declared panel figure of a spec, its trials recomputed.

    Parameters
    ----------
    spec_report
        The spec's part of the report model.
    panels
        The declaration; every trial's sampler label must be one of the spec's.

    Returns
    -------
    PanelFigure
        ``by_trial``: the first shown scene, a column per trial, its pattern above its
        reconstruction; ``by_image``: a column per shown scene, its ground truth above each
        trial's reconstruction.
    """
    spec = spec_report.spec
    labels = image_labels(spec.scenes)
    scenes = [s for s in labels if paper_image(s) in panels.images] or list(labels)[:panels.count]
    if panels.arrangement == "by_trial":
        scene = scenes[0]
        patterns, depths = [], []
        for trial in panels.trials:
            _, acquisition, depth, score = _recompute(spec, scene, trial)
            patterns.append(PanelTile(acquisition.mask, "pattern",
                                      f"{trial.caption}\n{acquisition.ratio_achieved:.2%} sampled"))
            depths.append(PanelTile(depth, "depth", f"{spec.reconstructors[0].method}: {score:.2f} dB"))
        return PanelFigure(panels.figure, f"{panels.title}, {labels[scene]} ({spec.name})",
                           (tuple(patterns), tuple(depths)))
    truths: list[PanelTile] = []
    rows: list[list[PanelTile]] = [[] for _ in panels.trials]
    for scene in scenes:
        for row, trial in zip(rows, panels.trials):
            scene_data, _, depth, score = _recompute(spec, scene, trial)
            row.append(PanelTile(depth, "depth", f"{trial.caption}: {score:.2f} dB"))
        truths.append(PanelTile(np.nan_to_num(scene_data.depth), "depth", f"{labels[scene]}: ground truth"))
    return PanelFigure(panels.figure, f"{panels.title}, {spec.reconstructors[0].method}, unknown={spec.unknown[0]} "
                                      f"({spec.name})", (tuple(truths),) + tuple(tuple(row) for row in rows))


def _recompute(spec: ExperimentSpec, scene: str, trial: PanelTrial):
    """One trial's scene, acquisition, reconstruction and PSNR, under the spec's first convention,
    reconstructor and seed."""
    from ..metrics import psnr
    from ..reconstruct import reconstruct
    from .trial import load_trial_scene, sample_for

    sampler = next(s for s in spec.samplers if s.label == trial.sampler)
    config = spec.config_for(Cell(scene, spec.unknown[0], sampler, Budget("xi", trial.ratio), spec.reconstructors[0],
                                  trial.ratio))
    scene_data = load_trial_scene(config)
    acquisition = sample_for(config, scene_data, spec.seed)
    depth, _ = reconstruct(acquisition, method=config["reconstructor"], **config["reconstructor_options"])
    truth = np.nan_to_num(scene_data.depth, nan=0.0)
    score = psnr(depth, truth, mask=scene_data.valid if config["unknown"] == "mask" else None)
    return scene_data, acquisition, depth, score


__all__ = ["panel_figure", "recompute_panels"]
