"""Every sampler the library has, one entry each, holding everything the library knows of it.

An entry (:class:`Sampler`) gives the sampling function, its options record (a frozen dataclass
that checks itself, declared beside the function), the pattern kind it stores (Sec. III-B: none,
representatives, full), its memory model (eq. 20 "grid", eq. 15 "irregular", eq. 31 "knn"),
whether it draws at random (and so takes ``rng``), how a decoder rebuilds its positions from the
stored pattern code (``layout``), how an experiment budget enters its options, and its help line.

``sparsescan.sample``, the CLI (its ``--sampler`` choices and every sampler option), experiment
specs and trials, ``budget``, ``timing``, the frame container and the reports read this table;
nothing else lists samplers. Adding a sampler is one file plus one entry
(docs/adding-a-sampler.md).
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import Field, dataclass, field
from typing import TYPE_CHECKING, Any, SupportsFloat

from ..budget import MEMORY_MODELS, register_memory_model
from ..acquisition import PATTERN_KINDS
from .._validate import RngLike, add_entry
from ..options import DEPRECATED_NAMES, OptionsRecord
from .grid import GridOptions, measure_grid
from .kernel.grid import GRID_PHASES
from .jittered import JitteredOptions, measure_jittered
from .kernel.expand import NEIGHBOURHOODS
from .knn import KnnAdditiveOptions, KnnOptions, measure_knn, measure_knn_additive
from .oracle import OracleOptions, measure_oracle
from .random import RandomOptions, measure_random
from .streaming import KnnStreamingOptions, measure_knn_streaming
from .twostage import TwoStageOptions, measure_twostage, measure_twostage_rgb

if TYPE_CHECKING:
    from ..acquisition import Acquisition
    from ..sensor import SimulatedLidar
    from .previous import PreviousFrame


# --- how a decoder rebuilds positions ----------------------------------------------------------

@dataclass(frozen=True)
class PatternLayout:
    """What rebuilds a stored pattern's positions: the (pilot) grid's ratio, at least ``minimum``
    positions per axis, and for a k-NN pattern the neighbourhood its S_eta expands by."""

    grid_ratio: float
    minimum: int = 1
    neighbourhood: str | None = None
    phase: str = "centred"


def _fraction(params: Mapping[str, Any], key: str) -> float:
    value = params.get(key)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not _finite(value) \
            or not 0.0 < float(value) < 1.0:
        raise ValueError(f"params[{key!r}] must be a number in (0, 1); got {value!r}")
    return float(value)


def _finite(number: SupportsFloat) -> bool:
    try:
        return math.isfinite(number)
    except OverflowError:  # an integer too large for a float
        return False


def _neighbourhood(params: Mapping[str, Any]) -> str:
    # Frames written before NAMES.md carry the neighbourhood as "shape".
    key = "neighbourhood" if "neighbourhood" in params or "shape" not in params else "shape"
    name = params.get(key)
    if name not in NEIGHBOURHOODS:
        raise ValueError(f"params[{key!r}] must be one of {NEIGHBOURHOODS}; got {name!r}")
    return name


def _phase(params: Mapping[str, Any]) -> str:
    # Frames written before the phase option carry none: they are centred.
    phase = params.get("phase", "centred")
    if phase not in GRID_PHASES:
        raise ValueError(f"params['phase'] must be one of {GRID_PHASES}; got {phase!r}")
    return phase


def _grid_layout(params: Mapping[str, Any]) -> PatternLayout:
    return PatternLayout(_fraction(params, "ratio"), phase=_phase(params))


def _knn_layout(params: Mapping[str, Any]) -> PatternLayout:
    neighbourhood = _neighbourhood(params)
    ratio = _fraction(params, "alpha") * _fraction(params, "ratio")
    if not ratio > 0.0:
        raise ValueError(f"the pilot ratio alpha * ratio underflows to {ratio!r}")
    return PatternLayout(ratio, minimum=2, neighbourhood=neighbourhood, phase=_phase(params))


def _additive_layout(params: Mapping[str, Any]) -> PatternLayout:
    return PatternLayout(_fraction(params, "pilot_ratio"), minimum=2, neighbourhood=_neighbourhood(params),
                         phase=_phase(params))


# --- how an experiment's budget enters ---------------------------------------------------------

def _ratio_budget(ratio: float, params: Mapping[str, Any]) -> dict[str, Any]:
    return {**params, "ratio": ratio}


def _additive_budget(ratio: float, params: Mapping[str, Any]) -> dict[str, Any]:
    # Fig. 8: the budget is the total ratio; what lies above the pilot grid is the added fraction.
    if "pilot_ratio" not in params:
        raise ValueError("knn-additive needs params['pilot_ratio'] (the grid's xi0) beside a budget")
    return {**params, "extra_ratio": ratio - float(params["pilot_ratio"])}


# --- the entries -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Sampler:
    """Everything the library knows of one sampler (see the module docstring).

    ``function(lidar, record, rng)`` samples with a checked ``options`` record, which it trusts:
    every option is checked once, when the record is made.
    """

    name: str
    function: Callable[[SimulatedLidar, Any, RngLike], Acquisition]
    options: type[OptionsRecord]
    pattern_kind: str
    memory_model: str
    randomised: bool
    help: str
    label: str = ""
    layout: Callable[[Mapping[str, Any]], PatternLayout] | None = None
    with_budget: Callable[[float, Mapping[str, Any]], dict[str, Any]] = _ratio_budget
    #: The option the CLI's ``--ratio`` fills.
    ratio_option: str = "ratio"
    needs_ground_truth: bool = False
    #: A temporal sampler: its function takes (lidar, record, rng, previous), ``previous`` being the
    #: frame loop's :class:`~sparsescan.sampling.previous.PreviousFrame` (None on a first frame).
    uses_previous: bool = False
    option_names: frozenset[str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.pattern_kind not in PATTERN_KINDS:
            raise ValueError(f"sampler {self.name!r}: pattern_kind must be one of {PATTERN_KINDS}; "
                             f"got {self.pattern_kind!r}")
        if self.memory_model not in MEMORY_MODELS:
            raise ValueError(f"sampler {self.name!r}: memory_model must be one of {MEMORY_MODELS}; "
                             f"got {self.memory_model!r}")
        if (self.layout is None) != (self.pattern_kind == "full"):
            raise ValueError(f"sampler {self.name!r}: a layout rebuilds the positions of patterns 'none' "
                             "and 'representatives'; an irregular ('full') pattern stores its own map")
        if not issubclass(self.options, OptionsRecord):
            raise TypeError(f"sampler {self.name!r}: options must be an OptionsRecord dataclass")
        if not _takes_positionals(self.function, 4 if self.uses_previous else 3):
            raise TypeError(f"sampler {self.name!r}: function must take (lidar, options record, rng) "
                            "positionally, as sampling.grid.measure_grid does; a keyword-options function "
                            "such as sample_grid is what it wraps")
        object.__setattr__(self, "label", self.label or self.name)
        object.__setattr__(self, "option_names", frozenset(self.options.field_names()))

    def options_from(self, options: Mapping[str, Any]) -> OptionsRecord:
        """The checked options record of ``options``; an option this sampler does not take is refused.

        Parameters
        ----------
        options : mapping
            Keyword options (deprecated names are renamed with a DeprecationWarning).

        Returns
        -------
        OptionsRecord
            The sampler's checked record.

        Raises
        ------
        OptionError
            An option the sampler does not take, or a required one missing (a ValueError and a
            TypeError).
        ValueError
            A value outside what the field allows (naming it).
        """
        return self.options.from_options(options, owner=f"sampler {self.name!r}", names=self.option_names)

    def __call__(self, lidar: SimulatedLidar, **options: Any) -> Acquisition:
        """Sample with keyword options (``SAMPLERS[name](lidar, ratio=..., rng=...)``): they are
        checked into the record, then :meth:`run`. Only a sampler that draws at random takes ``rng``."""
        rng = options.pop("rng", None) if self.randomised else None
        return self.run(lidar, self.options_from(options), rng)

    def run(self, lidar: SimulatedLidar, record: OptionsRecord, rng: RngLike = None,
            previous: PreviousFrame | None = None) -> Acquisition:
        """Sample through ``lidar`` with the checked options ``record``.

        Parameters
        ----------
        lidar : SimulatedLidar
            The sensor over the scene.
        record : OptionsRecord
            The checked options (:meth:`options_from`): the sampler checks none of them again.
        rng : numpy.random.Generator, int or None
            The randomness of a sampler that draws at random; the others ignore it.
        previous : PreviousFrame or None
            The frame before (the frame loop's); only a sampler with ``uses_previous`` reads it.

        Returns
        -------
        Acquisition
            What the sampler measured.

        Raises
        ------
        TypeError
            When ``record`` is not this sampler's options record (the sampler refuses it).
        """
        if self.uses_previous:
            return self.function(lidar, record, rng if self.randomised else None, previous)  # type: ignore[call-arg]
        return self.function(lidar, record, rng if self.randomised else None)


def _takes_positionals(function: Callable[..., Any], count: int) -> bool:
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # a builtin without a signature: taken on trust
        return True
    try:
        signature.bind(*([None] * count))
    except TypeError:
        return False
    return True


SAMPLERS: dict[str, Sampler] = {}


def register(entry: Sampler) -> Sampler:
    """Add ``entry`` to the registry (and its memory model to ``sparsescan.budget``).

    Parameters
    ----------
    entry : Sampler
        The new sampler's entry.

    Returns
    -------
    Sampler
        ``entry``.

    Raises
    ------
    TypeError
        When ``entry`` is no Sampler.
    ValueError
        When a sampler of that name is registered already.
    """
    add_entry(SAMPLERS, entry, kind=Sampler, what="sampler")
    register_memory_model(entry.name, entry.memory_model)
    return entry


for _entry in (
    Sampler("grid", measure_grid, GridOptions, "none", "grid", False, label="Uniform grid",
            help="Uniform grid of eq. 25-26; its pattern costs nothing to store (eq. 20).", layout=_grid_layout),
    Sampler("random", measure_random, RandomOptions, "full", "irregular", True, label="Random",
            help="Uniform random sampling; the N-bit map of eq. 15."),
    Sampler("jittered", measure_jittered, JitteredOptions, "full", "irregular", True, label="Jittered grid",
            help="One pixel drawn uniformly in each cell of the grid (stratified); the N-bit map of eq. 15."),
    Sampler("oracle", measure_oracle, OracleOptions, "full", "irregular", True, label="[12] oracle",
            needs_ground_truth=True,
            help="Gradient sampling on the true gradient [12]: the upper reference, not a real LiDAR's."),
    Sampler("knn", measure_knn, KnnOptions, "representatives", "knn", True, label="This work (k-NN)",
            layout=_knn_layout, help="The paper's sampler (Alg. 1): pilot grid, gradient sampling, k-NN expansion."),
    Sampler("knn-additive", measure_knn_additive, KnnAdditiveOptions, "representatives", "knn", True,
            label="k-NN additive", layout=_additive_layout, with_budget=_additive_budget,
            ratio_option="pilot_ratio",
            help="Fig. 7-8: a grid at --ratio (xi0) plus --extra-ratio of N by k-NN expansion."),
    Sampler("knn-streaming", measure_knn_streaming, KnnStreamingOptions, "representatives", "knn", True,
            label="k-NN streaming", layout=_knn_layout,
            help="Alg. 1 in a single pass: each pilot row refined as the next one is measured."),
    Sampler("twostage", measure_twostage, TwoStageOptions, "full", "irregular", True, label="[13] two-stage",
            help="Two-stage sampling [13]: random pilot, reconstruction, gradient refinement."),
    Sampler("twostage-rgb", measure_twostage_rgb, TwoStageOptions, "full", "irregular", True,
            label="[13] w/ RGB", help="Two-stage sampling [13] with the pilot placed on the colour view's gradient."),
):
    register(_entry)


def sampler(name: str) -> Sampler:
    """The entry of ``name``; a ValueError lists the registered samplers.

    Parameters
    ----------
    name : str
        A registered sampler.

    Returns
    -------
    Sampler
        Its entry.

    Raises
    ------
    ValueError
        When ``name`` is not registered.
    """
    try:
        return SAMPLERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"sampler must be one of {', '.join(SAMPLERS)}; got {name!r}") from None


def all_option_fields() -> dict[str, tuple[tuple[str, Field[Any]], ...]]:
    """Each option name any sampler takes, with the dataclass fields that declare it (first wins
    for help text); the CLI builds one option per name.

    Returns
    -------
    dict
        Option name -> ((sampler name, dataclass field), ...).
    """
    import dataclasses

    out: dict[str, list[tuple[str, Field[Any]]]] = {}
    for entry in SAMPLERS.values():
        for item in dataclasses.fields(entry.options):
            out.setdefault(item.name, []).append((entry.name, item))
    return {name: tuple(items) for name, items in out.items()}


__all__ = ["DEPRECATED_NAMES", "GridOptions", "JitteredOptions", "KnnAdditiveOptions", "KnnOptions", "KnnStreamingOptions",
           "OracleOptions", "PatternLayout", "RandomOptions", "SAMPLERS", "Sampler", "TwoStageOptions",
           "all_option_fields", "register", "sampler"]
