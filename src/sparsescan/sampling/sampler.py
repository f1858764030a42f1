"""What a sampler is: its entry (:class:`Sampler`), declared once, beside its function.

A sampler's file declares its options record and decorates its sampling function with
:func:`declares`::

    @declares("grid", GridOptions, pattern_kind="none", memory_model="grid", randomised=False,
              layout=grid_layout, label="Uniform grid", help="Uniform grid of eq. 25-26 ...")
    def grid_sampler(lidar, options, rng):
        ...                                    # measure through lidar, stage by stage
        return SamplerResult(ratio_target=options.ratio, info={...})

The decorated name is the entry. The function says only what it alone knows (its pattern code,
its target ratio, what it drew, its info); :meth:`Sampler.run` makes the Acquisition from the
sensor's record with the entry's name and pattern kind and the params its record stores
(:meth:`sparsescan.options.OptionsRecord.stored`), so none of these is written twice.
:mod:`sparsescan.sampling.registry` lists the entries.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .._validate import RngLike, check_rng
from ..acquisition import PATTERN_KINDS, Acquisition
from ..budget import MEMORY_MODELS
from ..options import OptionsRecord

if TYPE_CHECKING:
    import numpy as np

    from ..sensor import SimulatedLidar
    from .previous import PreviousFrame


@dataclass(frozen=True)
class PatternLayout:
    """What rebuilds a stored pattern's positions: the (pilot) grid's ratio, at least ``minimum``
    positions per axis, and for a k-NN pattern the neighbourhood its S_eta expands by."""

    grid_ratio: float
    minimum: int = 1
    neighbourhood: str | None = None
    phase: str = "centred"


@dataclass(frozen=True)
class SamplerResult:
    """What a sampling function returns beside what the sensor recorded.

    ``ratio_target`` is the share of pixels it aimed at; ``pattern_code`` the pattern it stores
    (None for a pattern its params fix, the grid's); ``params`` what it decided at run time and a
    decoder or a rerun needs (the seed it drew with), added to the options its record stores;
    ``info`` diagnostics (tau, the engine used, counts).
    """

    ratio_target: float
    pattern_code: np.ndarray | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    info: Mapping[str, Any] = field(default_factory=dict)


def ratio_budget(ratio: float, params: Mapping[str, Any]) -> dict[str, Any]:
    """An experiment's ratio budget as the sampler's ``ratio`` option (the default ``with_budget``)."""
    return {**params, "ratio": ratio}


@dataclass(frozen=True)
class Sampler:
    """Everything the library knows of one sampler (see the module docstring).

    ``function(lidar, record, rng)`` (``(lidar, record, rng, previous)`` where ``uses_previous``)
    samples with a checked ``options`` record, which it trusts, and returns a
    :class:`SamplerResult`: every option is checked once, when the record is made.
    """

    name: str
    function: Callable[..., SamplerResult]
    options: type[OptionsRecord]
    pattern_kind: str
    memory_model: str
    randomised: bool
    help: str
    label: str = ""
    layout: Callable[[Mapping[str, Any]], PatternLayout] | None = None
    with_budget: Callable[[float, Mapping[str, Any]], dict[str, Any]] = ratio_budget
    #: The option the CLI's ``--ratio`` fills.
    ratio_option: str = "ratio"
    needs_ground_truth: bool = False
    #: A temporal sampler: its function takes (lidar, record, rng, previous), ``previous`` being the
    #: frame loop's :class:`~sparsescan.sampling.previous.PreviousFrame` (None on a first frame).
    uses_previous: bool = False
    #: How a receiver rebuilds a "predicted" pattern: ``replan(shape, params, pattern_code,
    #: previous=, pose=, timestamp=) -> flat indices``, from its previous decoded frame and the
    #: current pose (or, for a frame the planner could not predict, from its stored S_eta).
    replan: Callable[..., Any] | None = None
    option_names: frozenset[str] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.pattern_kind not in PATTERN_KINDS:
            raise ValueError(f"sampler {self.name!r}: pattern_kind must be one of {PATTERN_KINDS}; "
                             f"got {self.pattern_kind!r}")
        if self.memory_model not in MEMORY_MODELS:
            raise ValueError(f"sampler {self.name!r}: memory_model must be one of {MEMORY_MODELS}; "
                             f"got {self.memory_model!r}")
        if (self.layout is None) != (self.pattern_kind in ("full", "predicted")):
            raise ValueError(f"sampler {self.name!r}: a layout rebuilds the positions of patterns 'none' "
                             "and 'representatives'; an irregular ('full') pattern stores its own map, a "
                             "'predicted' one is rebuilt by replan")
        if (self.replan is None) == (self.pattern_kind == "predicted"):
            raise ValueError(f"sampler {self.name!r}: a predicted pattern (and only one) is rebuilt by replan")
        if not (isinstance(self.options, type) and issubclass(self.options, OptionsRecord)):
            raise TypeError(f"sampler {self.name!r}: options must be an OptionsRecord dataclass")
        if self.ratio_option not in self.options.field_names():
            raise ValueError(f"sampler {self.name!r}: ratio_option {self.ratio_option!r} is not a field of "
                             f"{self.options.__name__}")
        if not _takes_positionals(self.function, 4 if self.uses_previous else 3):
            raise TypeError(f"sampler {self.name!r}: function must take (lidar, options record, rng"
                            f"{', previous' if self.uses_previous else ''}) positionally, as "
                            "sampling.grid's grid_sampler does")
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
        return self.options.from_options(options, owner=f"sampler {self.name!r}")

    def signature(self) -> inspect.Signature:
        """The keyword signature of this sampler's options, generated from its record: what
        ``sparsescan.sample(scene, name, ...)`` takes for it (``rng`` included: every sampler
        takes it, a deterministic one ignores it).

        Returns
        -------
        inspect.Signature
            Keyword-only parameters with the record's defaults and types.
        """
        parameters = list(self.options.signature().parameters.values())
        parameters.append(inspect.Parameter("rng", inspect.Parameter.KEYWORD_ONLY, default=None,
                                            annotation="numpy.random.Generator | int | None"))
        return inspect.Signature(parameters, return_annotation="Acquisition")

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
        OptionError
            When ``record`` is not this sampler's options record (a TypeError).
        TypeError
            When the function returns anything but a :class:`SamplerResult`.
        """
        self.options.require(record, owner=f"sampler {self.name!r}")
        check_rng(rng)  # refused even where unused: one seed serves every sampler, a bad one none
        rng = rng if self.randomised else None
        if self.uses_previous:
            result = self.function(lidar, record, rng, previous)
        else:
            result = self.function(lidar, record, rng)
        if not isinstance(result, SamplerResult):
            raise TypeError(f"sampler {self.name!r}: its function must return a SamplerResult (the run builds the "
                            f"Acquisition from the sensor's record); got {type(result).__name__}")
        params = record.stored()
        params.update(result.params)
        return Acquisition.measured_by(lidar, sampler=self.name, ratio_target=result.ratio_target,
                                       pattern_kind=self.pattern_kind, pattern_code=result.pattern_code,
                                       params=params, info=dict(result.info))


def declares(name: str, options: type[OptionsRecord], **entry: Any) -> Callable[[Callable[..., SamplerResult]], Sampler]:
    """Decorate a sampling function: the decorated name becomes its :class:`Sampler` entry.

    Parameters
    ----------
    name : str
        The sampler's registry name.
    options : type
        Its options record.
    **entry
        The other fields of :class:`Sampler` (``pattern_kind``, ``memory_model``, ``randomised``,
        ``help``, and the optional ones).

    Returns
    -------
    callable
        The decorator.
    """
    def decorate(function: Callable[..., SamplerResult]) -> Sampler:
        return Sampler(name=name, function=function, options=options, **entry)

    return decorate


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


__all__ = ["PatternLayout", "Sampler", "SamplerResult", "declares", "ratio_budget"]
