"""The option declarations several samplers' records share: each rule and help line written once.

Each sampler's options record lives beside its sampling function (``grid.py``, ``knn.py``, ...)
and declares its fields with :func:`sparsescan.options.option`; the declarations below are the
ones more than one record takes.
"""

from __future__ import annotations

from typing import TypeVar

from ..limits import MAX_TAU_ITERATIONS
from ..options import OptionDeclaration, OptionsRecord
from .engine import ENGINES
from .kernel.draw import DRAWS
from .kernel.expand import NEIGHBOURHOODS, resolve_neighbourhood
from .kernel.grid import GRID_PHASES
from .kernel.pipeline import check_alpha
from .kernel.tau import SOLVERS

_Record = TypeVar("_Record", bound=OptionsRecord)


def check_record(options: object, record: type[_Record]) -> _Record:
    """``options`` when it is a ``record``; a sampler's ``measure_*`` function trusts what its
    record checked, so anything else is refused here, naming what it takes."""
    if not isinstance(options, record):
        raise TypeError(f"options must be a {record.__name__} record ({record.__name__}.from_options, or the "
                        f"sampler's keyword function); got {type(options).__name__}")
    return options


RATIO: OptionDeclaration = dict(check="fraction", help="Sampling ratio xi in (0, 1): the share of the pixels measured.")
ENGINE: OptionDeclaration = dict(check="choice", choices=ENGINES, optional=True,
                                 help="Kernel: native (Rust) or numpy (the reference); default native when built.")
PHASE: OptionDeclaration = dict(check="choice", choices=GRID_PHASES,
                                help="(Pilot) grid start: centred (Sec. IV-C) or origin (ceil(i*step), Table V's grid).")
SOLVER: OptionDeclaration = dict(check="choice", choices=SOLVERS, help="How tau of eq. 8 is solved.")
ITERATIONS: OptionDeclaration = dict(check="positive_int", maximum=MAX_TAU_ITERATIONS,
                                     help="Iteration cap of the tau solver.")
DRAW: OptionDeclaration = dict(check="choice", choices=DRAWS,
                               help="Bernoulli draw of the representatives, or the largest gradients.")
K: OptionDeclaration = dict(check="choice", choices=(4, 8), help="k-NN expansion: 4 or 8 neighbours.")
NEIGHBOURHOOD: OptionDeclaration = dict(
    check="choice", choices=NEIGHBOURHOODS, optional=True,
    help="k-NN neighbourhood of Fig. 3 (default: square for k=4, 8nn for k=8).")
ALPHA: OptionDeclaration = dict(check="fraction", help="Pilot share of the budget (eq. 25), in (0, 1).")


class NeighbourhoodChecks:
    """Cross-field checks of the k-NN records: k and the neighbourhood agree (None becomes the
    default neighbourhood of k), and alpha, where the record has it, is feasible (eq. 29)."""

    # The fields the k-NN records declare (a plain mixin: dataclass fields come from the records).
    k: int
    neighbourhood: str | None

    def check(self) -> None:
        object.__setattr__(self, "neighbourhood", resolve_neighbourhood(self.k, self.neighbourhood))
        if hasattr(self, "alpha"):
            check_alpha(getattr(self, "alpha"), self.k)
