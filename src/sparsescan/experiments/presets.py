"""The paper's tables and figures as experiment specs (``sparsescan reproduce NAME``).

Each preset comes in two sizes. The full one follows the paper (whole images, its trial counts,
the reconstructors' default iteration limits). ``quick=True`` keeps every axis that the paper's
comparison is about but shrinks the work so that all presets together run in about 15 minutes on
2 cores: centred crops, fewer trials, fewer ratios or images, capped iterations. Quick numbers are
therefore *not* comparable to the paper's digit for digit (a crop has other edges than the whole
image); they show the ordering and the size of the effects. Each spec's ``notes`` say exactly what
was reduced.

Unknown pixels (Middlebury's value 0): ``table3`` and ``fig11`` run both conventions, "zero"
(kept as depth 0, as the authors' MATLAB pipeline most likely did: it reads the PNG as it is) and
"mask" (excluded from the returns and the score). The other presets run "zero" by default, the
reading closest to the paper; ``unknown=`` overrides that for any preset.

Readings of the paper where it is silent (each also in the spec's notes):

- The "proposed" sampler of Tables I, V and Fig. 11 is 4-NN square with alpha = 0.5.
- Table II's image (Fig. 9) is not named; we use Aloe. Its reconstructor is not named either;
  we use ADMM WT+CT, as for Table III in the same section.
- Table III's header says chi, but Sec. V-A solves the conventional problem and Table VI's text
  says [13] was "adjusted to" xi there; so Table III runs every method at xi = the column value.
- Fig. 8's image is not named; the full preset averages the six testbeds.
- Fig. 11 uses "24 disparity images" of Middlebury 2005/2006 without listing them; the data holds
  27 such scenes and we run all 27 (averages over all 27 are what we report).

Image size and grid phase (issue 13; docs/experiments.md "Fidelity"): every preset takes
``size=`` ("512x512", or "512" for the longer side) with ``resample=`` (bicubic, bilinear,
nearest), which resizes each scene's ground truth before sampling (the scene query
``?size=...&resample=...`` of data/resize.py, so the size is in every trial's recorded scene), and
``grid_phase=`` ("centred", Sec. IV-C, or "origin", the phase that reproduces Table V's grid row),
which reaches the grid and the k-NN samplers' pilot grids. The defaults are the ThirdSize images as
shipped and the centred grid. A non-default choice is added to the spec's name and metadata.

``beyond`` is not the paper's: it asks whether k-NN sampling (any k, neighbourhood, alpha) with
the best reconstructor per rate reaches [13]'s Table III averages (see :func:`beyond`).
"""

from __future__ import annotations

import dataclasses
from typing import TypedDict

from ..data.resize import resize_request
from ..data.source import format_source, parse_source
from ..sampling.kernel.grid import GRID_PHASES
from .preset_report import PanelTrial, PatternPanels, PresetReport
from .spec_axes import Budget, ReconstructorSpec, SamplerSpec
from .spec_grid import ExperimentSpec

SIX_TESTBEDS = (
    "middlebury/2006/Aloe", "middlebury/2005/Art", "middlebury/2006/Baby2",
    "middlebury/2005/Dolls", "middlebury/2005/Moebius", "middlebury/2006/Rocks1",
)
MIDDLEBURY_27 = tuple(f"middlebury/2005/{n}" for n in ("Art", "Books", "Dolls", "Laundry", "Moebius", "Reindeer")) + tuple(
    f"middlebury/2006/{n}" for n in (
        "Aloe", "Baby1", "Baby2", "Baby3", "Bowling1", "Bowling2", "Cloth1", "Cloth2", "Cloth3", "Cloth4",
        "Flowerpots", "Lampshade1", "Lampshade2", "Midd1", "Midd2", "Monopoly", "Plastic", "Rocks1", "Rocks2",
        "Wood1", "Wood2"))
RATIOS = (0.05, 0.10, 0.15, 0.20, 0.25)
#: Every preset name, in the order ``all`` runs them.
PRESETS = ("table1", "table2", "table3", "table4", "table5", "table6", "fig8", "fig11")
#: Presets beyond the paper: not part of ``all``.
EXTRA_PRESETS = ("beyond",)
#: Presets that are arithmetic only (nothing to run; the report computes them).
ARITHMETIC = ("table4",)
#: Samplers with a (pilot) grid, which take the ``phase`` option.
_GRID_SAMPLERS = ("grid", "knn", "knn-additive")

class QuickSizes(TypedDict):
    """What the quick presets shrink: crops, rates, solver caps, trial counts, scenes."""

    crop: tuple[int, int]
    ratios: tuple[float, ...]
    admm_iterations: int
    l1_tv2_iterations: int
    table1_trials: int
    table2_trials: int
    table5_trials: int
    fig8_extras: tuple[float, ...]
    fig11_scenes: tuple[str, ...]
    fig11_ratios: tuple[float, ...]


#: The sizes of the quick presets: measured to fit about 15 minutes for all of them on 2 cores.
QUICK: QuickSizes = {
    "crop": (96, 128),
    "ratios": RATIOS,
    "admm_iterations": 60,
    "l1_tv2_iterations": 150,
    "table1_trials": 10,
    "table2_trials": 3,
    "table5_trials": 2,
    "fig8_extras": (0.01, 0.03, 0.05, 0.10),
    "fig11_scenes": MIDDLEBURY_27,
    "fig11_ratios": RATIOS,
}


def _knn(label: str, k: int, neighbourhood: str, **extra) -> SamplerSpec:
    return SamplerSpec("knn", label, {"k": k, "neighbourhood": neighbourhood, "alpha": 0.5, **extra})


def _twostage(name: str, label: str, quick: bool) -> SamplerSpec:
    """[13]; its intermediate ADMM WT+CT is capped like the final one in the quick presets."""
    params = {"reconstructor_options": {"max_iterations": QUICK["admm_iterations"]}} if quick else {}
    return SamplerSpec(name, label, params)


def _admm(method: str, quick: bool) -> ReconstructorSpec:
    options = {"max_iterations": QUICK["admm_iterations"]} if quick else {}
    return ReconstructorSpec(method, method, options)


def _l1_tv2(method: str, quick: bool) -> ReconstructorSpec:
    options = {"max_iterations": QUICK["l1_tv2_iterations"]} if quick else {}
    return ReconstructorSpec(method, method, options)


def _common(quick: bool, unknown, default_unknown) -> dict:
    return {
        "crop": QUICK["crop"] if quick else None,
        "unknown": tuple(unknown) if unknown is not None else default_unknown,
    }


def _name(base: str, quick: bool) -> str:
    return f"{base}-quick" if quick else base


def _quick_note(quick: bool, what: str) -> tuple:
    if not quick:
        return ()
    return (f"quick: centred {QUICK['crop'][0]}x{QUICK['crop'][1]} crops; {what}",)


def table1(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    trials = QUICK["table1_trials"] if quick else 100
    return ExperimentSpec(
        name=_name("table1", quick), scenes=SIX_TESTBEDS,
        samplers=(_knn("proposed", 4, "square"),),
        budgets=tuple(Budget("xi", r) for r in RATIOS),
        reconstructors=(ReconstructorSpec("none"),), trials=trials,
        unknown=tuple(unknown) if unknown is not None else ("zero",),
        description="Table I: running time of the proposed sampler (t_pos) per image and sampling ratio.",
        notes=("Whole images in both sizes (a crop would time a smaller problem).",
               f"{trials} trials per cell (paper: 100).",
               "Ours is the sampler's own compute time in this process (Acquisition.t_pos_s); the paper's is "
               "MATLAB 2018b on an Intel Core i5 at 3.2 GHz, single thread."),
        metadata={"preset": "table1", "quick": quick},
    )


def table2(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    trials = QUICK["table2_trials"] if quick else 32
    return ExperimentSpec(
        name=_name("table2", quick), scenes=("middlebury/2006/Aloe",),
        samplers=(SamplerSpec("grid", "Uniform grid"), _twostage("twostage", "Two-stage sampling [13]", quick),
                  _knn("Proposed w/ 4-NN square", 4, "square"), _knn("Proposed w/ 4-NN diamond", 4, "diamond")),
        budgets=(Budget("xi", 0.1),), reconstructors=(_admm("admm-wtct", quick),), trials=trials,
        description="Table II / Fig. 9: four sampling patterns at xi = 0.1, achieved ratio and mean PSNR.",
        notes=("The paper does not name Fig. 9's image; we use Aloe. Reconstructor: ADMM WT+CT (as Table III).",
               f"{trials} trials (paper: 32).") + _quick_note(quick, f"ADMM capped at {QUICK['admm_iterations']} iterations."),
        metadata={"preset": "table2", "quick": quick},
        **_common(quick, unknown, ("zero",)),
    )


def _table3_samplers(quick: bool) -> tuple:
    return (SamplerSpec("grid", "Grid"), _twostage("twostage-rgb", "[13] w/ RGB", quick), _twostage("twostage", "[13]", quick),
            _knn("k=4 square", 4, "square"), _knn("k=4 diamond", 4, "diamond"), _knn("k=8", 8, "8nn"))


def table3(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    ratios = QUICK["ratios"] if quick else RATIOS
    return ExperimentSpec(
        name=_name("table3", quick), scenes=SIX_TESTBEDS, samplers=_table3_samplers(quick),
        budgets=tuple(Budget("xi", r) for r in ratios), reconstructors=(_admm("admm-wtct", quick),),
        trials=1 if quick else 4,
        description="Table III: PSNR of ADMM WT+CT for six methods, six images, five ratios (conventional problem).",
        notes=("Run at xi = the column value for every method (the header's chi is read as xi, see module notes).",
               "Both unknown-pixel conventions by default.", "Paper: trial count not stated; full preset 4 trials.")
        + _quick_note(quick, f"1 trial; ADMM WT+CT (final and [13]'s intermediate) capped at "
                             f"{QUICK['admm_iterations']} iterations."),
        metadata={"preset": "table3", "quick": quick},
        **_common(quick, unknown, ("zero", "mask")),
    )


def table5(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    trials = QUICK["table5_trials"] if quick else 10
    return ExperimentSpec(
        name=_name("table5", quick), scenes=SIX_TESTBEDS,
        samplers=(SamplerSpec("grid", "Uniform grid"), SamplerSpec("oracle", "[12]"), _twostage("twostage", "[13]", quick),
                  _knn("This work", 4, "square")),
        budgets=tuple(Budget("chi", r) for r in RATIOS), reconstructors=(ReconstructorSpec("none"),), trials=trials,
        unknown=tuple(unknown) if unknown is not None else ("zero",),
        description="Table V: the sampling ratio each sampler achieves at Table IV's xi, mean over the six images.",
        notes=("Whole images in both sizes (the achieved ratio depends on the image size).",)
        + (("quick: [13]'s intermediate ADMM WT+CT capped at "
            f"{QUICK['admm_iterations']} iterations (it changes where, not how many, samples go).",) if quick else ())
        + (f"{trials} trials per cell; N/A where the memory model leaves no room for samples.",),
        metadata={"preset": "table5", "quick": quick},
    )


def table6(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    ratios = QUICK["ratios"] if quick else RATIOS
    return ExperimentSpec(
        name=_name("table6", quick), scenes=SIX_TESTBEDS,
        samplers=(SamplerSpec("grid", "Grid"), _twostage("twostage", "[13]", quick), SamplerSpec("oracle", "[12]"),
                  _knn("k=4 square", 4, "square"), _knn("k=4 diamond", 4, "diamond"), _knn("k=8", 8, "8nn")),
        budgets=tuple(Budget("chi", r) for r in ratios), reconstructors=(_admm("admm-wtct", quick),),
        trials=1 if quick else 4,
        description="Table VI: Problem 2b, each method at the xi its memory allows (Table IV); N/A where infeasible.",
        notes=("xi from chi by budget.max_ratio (eq. 17, 21, 32; n = 8, alpha = 0.5).",)
        + _quick_note(quick, f"1 trial; ADMM WT+CT (final and [13]'s intermediate) capped at "
                             f"{QUICK['admm_iterations']} iterations."),
        metadata={"preset": "table6", "quick": quick},
        **_common(quick, unknown, ("zero",)),
    )


#: Fig. 8: the pilot grid's ratio, and the three patterns that add points to it (label, k, neighbourhood).
_FIG8_PILOT = 0.10
_FIG8_GRID = "Grid 10%"
_FIG8_PATTERNS = (("4-NN, square", 4, "square"), ("4-NN, diamond", 4, "diamond"), ("8-NN", 8, "8nn"))


def fig8(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    extras = QUICK["fig8_extras"] if quick else tuple(round(0.01 * i, 2) for i in range(1, 11))
    pilot = _FIG8_PILOT
    additive = tuple(SamplerSpec("knn-additive", label, {"pilot_ratio": pilot, "k": k, "neighbourhood": neighbourhood})
                     for label, k, neighbourhood in _FIG8_PATTERNS)
    return ExperimentSpec(
        name=_name("fig8", quick), scenes=("middlebury/2006/Aloe",) if quick else SIX_TESTBEDS,
        samplers=(SamplerSpec("grid", _FIG8_GRID, budgets=(Budget("xi", pilot),)),) + additive,
        budgets=tuple(Budget("xi", round(pilot + e, 4)) for e in extras),
        reconstructors=(_admm("admm-wt", quick),), trials=1 if quick else 4,
        description="Fig. 8: a 10% grid plus 1..10% points added by k-NN expansion, reconstructed by ADMM (wavelets).",
        notes=("Budget = total ratio; added fraction = budget - 0.10 (the pilot grid).",
               "The paper's image is not named; full: the six testbeds averaged, quick: Aloe.")
        + _quick_note(quick, f"added {extras}; 1 trial; ADMM capped at {QUICK['admm_iterations']} iterations."),
        metadata={"preset": "fig8", "quick": quick, "pilot_ratio": pilot},
        **_common(quick, unknown, ("zero",)),
    )


def fig11(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    ratios = QUICK["fig11_ratios"] if quick else RATIOS
    scenes = QUICK["fig11_scenes"] if quick else MIDDLEBURY_27
    options = {"max_iterations": QUICK["l1_tv2_iterations"]} if quick else {}
    return ExperimentSpec(
        name=_name("fig11", quick), scenes=scenes,
        samplers=(SamplerSpec("grid", "Grid"), _knn("4-NN square", 4, "square")),
        budgets=tuple(Budget("xi", r) for r in ratios),
        reconstructors=(ReconstructorSpec("l1-tv2", "L1-TV2", options),), trials=1 if quick else 4,
        description="Fig. 11: grid vs 4-NN square on the Middlebury 2005/2006 scenes, L1-TV2 [24]/[25], PSNR gain.",
        notes=(f"All {len(MIDDLEBURY_27)} Middlebury 2005/2006 ThirdSize scenes (the paper's 24 are not listed).",
               "Both unknown-pixel conventions by default.")
        + _quick_note(quick, f"{len(scenes)} scenes; 1 trial; L1-TV2 capped at "
                             f"{QUICK['l1_tv2_iterations']} iterations."),
        metadata={"preset": "fig11", "quick": quick},
        **_common(quick, unknown, ("zero", "mask")),
    )


class BeyondAxes(TypedDict):
    """The axes of the beyond preset."""

    alphas: tuple[float, ...]
    neighbourhoods: tuple[tuple[int, str], ...]
    reconstructors: tuple[str, ...]
    quick_scenes: tuple[str, ...]
    quick_ratios: tuple[float, ...]


#: beyond: the axes of the question (alpha at least 1/(k+1), where eta = (1 - alpha)/(k alpha) <= 1).
BEYOND: BeyondAxes = {
    "alphas": (0.25, 0.35, 0.5, 0.7),
    "neighbourhoods": ((4, "square"), (4, "diamond"), (8, "8nn")),
    "reconstructors": ("l1-tv2", "admm-wtct", "admm-wt"),
    "quick_scenes": ("middlebury/2006/Aloe", "middlebury/2005/Art"),
    "quick_ratios": (0.05, 0.10, 0.25),
}


def beyond(*, quick: bool = False, unknown=None) -> ExperimentSpec:
    """Does k-NN sampling reach [13]'s Table III averages? alpha x neighbourhood x reconstructor,
    with [13] itself (its published averages are the target; ours runs beside as a check)."""
    samplers = (SamplerSpec("grid", "Grid"), _twostage("twostage", "[13]", quick)) + tuple(
        SamplerSpec("knn", f"{k}-NN{' ' + neighbourhood if k == 4 else ''} a={alpha:g}",
                    {"k": k, "neighbourhood": neighbourhood, "alpha": alpha})
        for k, neighbourhood in BEYOND["neighbourhoods"] for alpha in BEYOND["alphas"]
        if alpha * (k + 1) >= 1.0)
    reconstructors = tuple(_admm(m, quick) if m.startswith("admm") else _l1_tv2(m, quick)
                           for m in BEYOND["reconstructors"])
    ratios = BEYOND["quick_ratios"] if quick else RATIOS
    return ExperimentSpec(
        name=_name("beyond", quick), scenes=BEYOND["quick_scenes"] if quick else SIX_TESTBEDS,
        samplers=samplers, budgets=tuple(Budget("xi", r) for r in ratios), reconstructors=reconstructors,
        trials=1 if quick else 2,
        description="Beyond the paper: k-NN (k, neighbourhood, alpha) x reconstructor against [13]'s Table III averages.",
        notes=("Target: [13]'s six-image Table III averages (published); the best k-NN row per rate is the answer.",
               "k-NN samples in linear time (one pass over the pilot grid); [13] needs a full reconstruction.")
        + _quick_note(quick, f"scenes {BEYOND['quick_scenes']}; ratios {ratios}; 1 trial; ADMM capped at "
                             f"{QUICK['admm_iterations']}, L1-TV2 at {QUICK['l1_tv2_iterations']} iterations."),
        metadata={"preset": "beyond", "quick": quick},
        **_common(quick, unknown, ("zero",)),
    )


_BUILDERS = {"table1": table1, "table2": table2, "table3": table3, "table5": table5, "table6": table6,
             "fig8": fig8, "fig11": fig11, "beyond": beyond}

#: How the report shows each preset: the sampler its gains are measured against, the figures of
#: its paper-layout tables and its pattern panels (:mod:`sparsescan.experiments.preset_report`).
#: The labels are the builders' own; tests/test_report.py checks that every one names a sampler
#: of the preset's specs.
PRESET_REPORTS: dict[str, PresetReport] = {
    "table1": PresetReport(),
    "table2": PresetReport(baseline="Uniform grid"),
    "table3": PresetReport(baseline="Grid", plots=("psnr_vs_budget",), budget_axis="sampling ratio ξ (%)"),
    "table5": PresetReport(baseline="Uniform grid"),
    "table6": PresetReport(baseline="Grid", plots=("psnr_vs_budget",), budget_axis="target compression ratio χ (%)"),
    # Fig. 7: the pilot grid, and each pattern with 5 % added, on the spec's first image.
    "fig8": PresetReport(baseline=_FIG8_GRID, panels=(PatternPanels(
        "fig7", "Fig. 7-style patterns and reconstructions", "by_trial",
        (PanelTrial(_FIG8_GRID, _FIG8_PILOT),) + tuple(PanelTrial(label, round(_FIG8_PILOT + 0.05, 4))
                                                       for label, _, _ in _FIG8_PATTERNS)),)),
    # Fig. 10: Aloe, Art and Moebius at 20 %, the grid beside 4-NN square.
    "fig11": PresetReport(baseline="Grid", plots=("gain_bars", "psnr_per_image"), panels=(PatternPanels(
        "fig10", "Fig. 10-style comparison", "by_image",
        (PanelTrial("Grid", 0.2, "grid 20%"), PanelTrial("4-NN square", 0.2, "4-NN square 20%")),
        images=("Aloe", "Art", "Moebius"), count=3),)),
    "beyond": PresetReport(baseline="Grid"),
}


def declared_report(spec: ExperimentSpec) -> PresetReport | None:
    """How the report shows ``spec``: its preset's :data:`PRESET_REPORTS` entry.

    Parameters
    ----------
    spec
        Any spec; a preset's names it in ``metadata["preset"]``.

    Returns
    -------
    PresetReport or None
        None for a spec that names no preset (or one this version does not know).
    """
    preset = spec.metadata.get("preset")
    return PRESET_REPORTS.get(preset) if isinstance(preset, str) else None


def preset_specs(name: str, *, quick: bool = False, unknown=None, size: str | None = None,
                 resample: str | None = None, grid_phase: str | None = None) -> list[ExperimentSpec]:
    """The specs a preset runs (``all``: every paper preset's; ``table4``: none, it is arithmetic).

    ``size``/``resample`` resize every scene before sampling, ``grid_phase`` sets the grid's and
    the k-NN pilot grid's phase (module notes); None keeps the default.
    """
    if name == "all":
        return [spec for each in PRESETS for spec in preset_specs(each, quick=quick, unknown=unknown, size=size,
                                                                    resample=resample, grid_phase=grid_phase)]
    if name not in PRESETS + EXTRA_PRESETS:
        raise ValueError(f"preset must be one of {', '.join(PRESETS + EXTRA_PRESETS + ('all',))}; got {name!r}")
    resize = resize_request(size, resample)
    if grid_phase is not None and grid_phase not in GRID_PHASES:
        raise ValueError(f"grid_phase must be one of {', '.join(GRID_PHASES)}; got {grid_phase!r}")
    if unknown is not None:
        unknown = (unknown,) if isinstance(unknown, str) else tuple(unknown)
    if name in ARITHMETIC:
        return []
    spec = _BUILDERS[name](quick=quick, unknown=unknown)
    if spec.unknown != _BUILDERS[name](quick=quick).unknown:
        # Another convention is another grid: give it its own name, so that it sits in the same
        # store beside the default run instead of being refused as a changed spec.
        spec = dataclasses.replace(spec, name=f"{spec.name}-{'-'.join(spec.unknown)}")
    if resize is not None:
        request = f"{resize.size_text}-{resize.resample}"
        spec = dataclasses.replace(
            spec, name=f"{spec.name}-{request}",
            scenes=tuple(format_source(dataclasses.replace(parse_source(scene), resize=resize))
                         for scene in spec.scenes),
            notes=spec.notes + (f"Ground truth resized to {request} before sampling (data/resize.py).",),
            metadata={**spec.metadata, "size": resize.size_text, "resample": resize.resample})
    if grid_phase not in (None, "centred"):
        spec = dataclasses.replace(
            spec, name=f"{spec.name}-{grid_phase}",
            samplers=tuple(dataclasses.replace(s, params={**s.params, "phase": grid_phase})
                           if s.name in _GRID_SAMPLERS else s for s in spec.samplers),
            notes=spec.notes + (f"Grid and k-NN pilot grids at phase {grid_phase!r}.",),
            metadata={**spec.metadata, "grid_phase": grid_phase})
    return [spec]
