"""Every reconstructor the library has, one entry each: what ``reconstruct`` runs, which options it
takes (an options record), and a description for the CLI and reports.

Adding a reconstructor is its own file plus one :class:`Reconstructor` entry in ``RECONSTRUCTORS``;
``reconstruct()``, the CLI's ``--reconstructor`` choices and options, experiment specs and the
two-stage sampler's intermediate step all read this table.

An option left at None means "the method's own default", so each default is written once, in the
method's signature. Solvers are imported when first run (the ADMM ones pull in the transforms).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .._validate import check_choice
from ..limits import MAX_SOLVER_ITERATIONS, MAX_WAVELET_LEVELS
from ..options import OptionsRecord, option
from .engine import ENGINES


@dataclass(frozen=True)
class NoOptions(OptionsRecord):
    """A method without options (the interpolations)."""


@dataclass(frozen=True)
class L1TV2Options(OptionsRecord):
    epsilon: float | None = option(None, check="nonnegative", optional=True,
                                   help="Constraint half-width on the normalised depth (default 0: exact).")
    tol: float | None = option(None, check="fraction", optional=True,
                               help="Stop when the mean relative change is below this.")
    max_iterations: int | None = option(None, check="positive_int", optional=True, maximum=MAX_SOLVER_ITERATIONS,
                                        help="Iteration cap (default: the method's own).")
    sigma: float | None = option(None, check="positive", optional=True, help="Dual step of the primal-dual solver.")
    initial: object = option(None, optional=True, cli=False, help="Starting depth (H, W); None: the biharmonic fill.")
    engine: str | None = option(None, check="choice", choices=ENGINES, optional=True, cli=False,
                                help="Rust kernel or numpy for each iteration (default: native when built).")


@dataclass(frozen=True)
class AdmmWTOptions(OptionsRecord):
    """The ADMM-WT options; their defaults live in ``reconstruct.admm.DEFAULTS`` and its signatures."""

    lambda1: float | None = option(None, check="positive", optional=True, help="Weight of the wavelet term.")
    beta: float | None = option(None, check="positive", optional=True, help="Weight of the TV term.")
    rho1: float | None = option(None, check="positive", optional=True, help="Penalty of the wavelet split.")
    mu: float | None = option(None, check="positive", optional=True, help="Penalty of the TV split.")
    gamma: float | None = option(None, check="positive", optional=True, help="Penalty of the data split.")
    penalty_decay: float | None = option(None, check="positive", optional=True, help="Penalty update factor.")
    residual_growth: float | None = option(None, check="positive", optional=True,
                                           help="Residual growth that triggers the penalty update.")
    tol: float | None = option(None, check="fraction", optional=True, help="Relative-change stopping tolerance.")
    max_iterations: int | None = option(None, check="positive_int", optional=True, maximum=MAX_SOLVER_ITERATIONS,
                                        help="Iteration cap per scale (default: the method's own).")
    wavelet: str | None = option(None, check="text", optional=True, help="PyWavelets wavelet name (default db2).")
    wavelet_levels: int | None = option(None, check="positive_int", optional=True, maximum=MAX_WAVELET_LEVELS,
                                        help="Wavelet levels.")
    multiscale: bool | None = option(None, check="flag", optional=True, help="Coarse-to-fine driver.")
    coarse_data: str | None = option(None, check="text", optional=True, help="How the coarse scales see the data.")
    initial: object = option(None, optional=True, cli=False, help="Starting depth (H, W).")


@dataclass(frozen=True)
class AdmmWTCTOptions(AdmmWTOptions):
    lambda2: float | None = option(None, check="positive", optional=True, help="Weight of the contourlet term.")
    rho2: float | None = option(None, check="positive", optional=True, help="Penalty of the contourlet split.")
    dfb_levels: object = option(None, optional=True, cli=False, help="Directional filter bank levels per scale.")
    fan_filters: str | None = option(None, check="text", optional=True, help="Fan filters of the DFB (default 9-7).")
    contourlet_step: str | None = option(None, check="text", optional=True,
                                         help="How the contourlet sub-problem is solved.")


@dataclass(frozen=True)
class BiharmonicOptions(OptionsRecord):
    """The real-time reconstructor's options; their defaults live in ``reconstruct.biharmonic``."""

    iterations: int | None = option(None, check="positive_int", optional=True, maximum=MAX_SOLVER_ITERATIONS,
                                    cli="--biharmonic-iterations",  # --iterations is the samplers'
                                    help="Conjugate-gradient steps per pyramid level (default 10).")
    edge: float | None = option(None, check="positive", optional=True,
                                help="Depth jump (0-1 scale) at which a sample's curvature weight halves.")
    engine: str | None = option(None, check="choice", choices=ENGINES, optional=True,
                                cli="--biharmonic-engine",  # --engine is the samplers'
                                help="Rust kernel or numpy reference (default: native when built).")
    holes: str | None = option(None, check="choice", choices=("auto", "off"), optional=True,
                               help="auto: a pattern with large empty regions (edge-hugging, the oracle's) "
                                    "is filled harmonically; off: always biharmonic (default auto).")


def _biharmonic(acquisition, *, callback=None, **options):
    from .biharmonic import biharmonic

    return biharmonic(acquisition, callback=callback, **options)


def _interpolation(method: str) -> Callable:
    def run(acquisition, *, callback=None):
        from . import interpolate

        solver = getattr(interpolate, f"interpolate_{method}")
        return solver(acquisition, callback=callback)

    return run


def _l1_tv2(variant: str) -> Callable:
    # The variant is the method's name, not an option (see Reconstructor.fixed).
    def run(acquisition, *, callback=None, **options):
        from .l1_tv2 import l1_tv2

        return l1_tv2(acquisition, variant=variant, callback=callback, **options)

    return run


def _admm(function: str) -> Callable:
    def run(acquisition, *, callback=None, **options):
        from . import admm

        return getattr(admm, function)(acquisition, callback=callback, **options)

    return run


@dataclass(frozen=True)
class Reconstructor:
    """One reconstruction method.

    ``run(acquisition, callback=..., **options)`` returns ``(depth, ReconstructionInfo)``;
    ``options`` is its options record type; ``iterative`` says whether it has iterations to cap
    or draw a progress bar of; ``total_iterations`` whether it knows its iteration total up front
    (the ADMM solvers count per scale).
    """

    name: str
    run: Callable
    options: type[OptionsRecord]
    description: str
    iterative: bool = False
    total_iterations: bool = False
    #: Options the method's name fixes (l1-tv2 / l1-tv2-diag: the variant), refused if given.
    fixed: Mapping = field(default_factory=dict)
    option_names: frozenset = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "option_names", frozenset(self.options.field_names()))

    def options_from(self, options: Mapping) -> OptionsRecord:
        """The checked options record of ``options`` (unknown keywords refused naming the method)."""
        for name in self.fixed:
            if name in options:
                raise TypeError(f"the {name} is chosen by the method name: {self.name!r} fixes "
                                f"{name}={self.fixed[name]!r}")
        return self.options.from_options(options, owner=f"method {self.name!r}", names=self.option_names)

    def given(self, record: OptionsRecord) -> dict:
        """The options set in ``record`` (None means the method's default, so it is not passed)."""
        return {name: value for name, value in record.as_kwargs().items() if value is not None}


RECONSTRUCTORS: dict[str, Reconstructor] = {entry.name: entry for entry in (
    Reconstructor("nearest", _interpolation("nearest"), NoOptions,
                  "Nearest returned sample (Voronoi cells)."),
    Reconstructor("linear", _interpolation("linear"), NoOptions,
                  "Piecewise-linear on the Delaunay triangulation of the samples."),
    Reconstructor("cubic", _interpolation("cubic"), NoOptions,
                  "Clough-Tocher cubic on the Delaunay triangulation of the samples."),
    Reconstructor("biharmonic", _biharmonic, BiharmonicOptions,
                  "Real-time: smoothest (biharmonic) surface through the samples, coarse-to-fine CG."),
    Reconstructor("l1-tv2", _l1_tv2("L1"), L1TV2Options,
                  "L1 of second differences [24] under the sample constraints (primal-dual).",
                  iterative=True, total_iterations=True, fixed={"variant": "L1"}),
    Reconstructor("l1-tv2-diag", _l1_tv2("L1-diag"), L1TV2Options,
                  "L1-TV2 with the mixed second difference as well.", iterative=True, total_iterations=True,
                  fixed={"variant": "L1-diag"}),
    Reconstructor("admm-wt", _admm("admm_wt"), AdmmWTOptions,
                  "ADMM with wavelet + TV regularisation (the paper's Fig. 8).", iterative=True),
    Reconstructor("admm-wtct", _admm("admm_wtct"), AdmmWTCTOptions,
                  "ADMM with wavelet + contourlet + TV regularisation [13].", iterative=True),
)}

#: Every reconstructor name, in the registry's order.
METHODS = tuple(RECONSTRUCTORS)


def reconstructor(name: str) -> Reconstructor:
    """The entry of ``name``; a ValueError lists the known methods."""
    check_choice(name, name="method", choices=tuple(RECONSTRUCTORS))
    return RECONSTRUCTORS[name]


__all__ = ["AdmmWTCTOptions", "AdmmWTOptions", "BiharmonicOptions", "L1TV2Options", "METHODS", "NoOptions", "RECONSTRUCTORS",
           "Reconstructor", "reconstructor"]
