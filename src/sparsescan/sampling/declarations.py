"""What several samplers' declarations share: option declarations, cross-field checks and the
readers of stored params that rebuild a (pilot) grid layout, each written once.

Each sampler's options record lives beside its sampling function (``grid.py``, ``knn.py``, ...)
and declares its fields with :func:`sparsescan.options.option`; the declarations below are the
ones more than one record takes.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any, SupportsFloat

from ..budget import check_alpha
from ..engine import ENGINES
from ..limits import MAX_TAU_ITERATIONS
from ..options import OptionDeclaration
from .kernel.draw import DRAWS
from .kernel.expand import NEIGHBOURHOODS, resolve_neighbourhood
from .kernel.grid import GRID_PHASES
from .kernel.tau import SOLVERS

RATIO: OptionDeclaration = dict(check="fraction", help="Sampling ratio xi in (0, 1): the share of the pixels measured.")
ENGINE: OptionDeclaration = dict(check="choice", choices=ENGINES, optional=True, stored="never",
                                 help="Kernel: native (Rust) or numpy (the reference); default native when built.")
# Frames and results written before the phase option existed are centred: the default is not stored.
PHASE: OptionDeclaration = dict(check="choice", choices=GRID_PHASES, stored="unless_default",
                                help="(Pilot) grid start: centred (Sec. IV-C) or origin (ceil(i*step), Table V's grid).")
SOLVER: OptionDeclaration = dict(check="choice", choices=SOLVERS, help="How tau of eq. 8 is solved.")
ITERATIONS: OptionDeclaration = dict(check="positive_int", stored="never", maximum=MAX_TAU_ITERATIONS,
                                     help="Iteration cap of the tau solver.")
DRAW: OptionDeclaration = dict(check="choice", choices=DRAWS,
                               help="Bernoulli draw of the representatives, or the largest gradients.")
K: OptionDeclaration = dict(check="choice", choices=(4, 8), help="k-NN expansion: 4 or 8 neighbours.")
NEIGHBOURHOOD: OptionDeclaration = dict(
    check="choice", choices=NEIGHBOURHOODS, optional=True,
    help="k-NN neighbourhood of Fig. 3 (default: square for k=4, 8nn for k=8).")
ALPHA: OptionDeclaration = dict(check="fraction", help="Pilot share of the budget (eq. 25), in (0, 1).")
KNN_ALPHA: OptionDeclaration = dict(check="fraction", help="Pilot share of the budget (eq. 25), in (0, 1) and at "
                                                         "least 1/(1+k), so that eta <= 1 (eq. 29).")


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


# --- reading stored params back (the frame container rebuilds positions from them) --------------

def fraction_param(params: Mapping[str, Any], key: str) -> float:
    """``params[key]``, a number in (0, 1), or a ValueError naming the key."""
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


def neighbourhood_param(params: Mapping[str, Any]) -> str:
    """The stored k-NN neighbourhood (under its deprecated name "shape" in older frames)."""
    key = "neighbourhood" if "neighbourhood" in params or "shape" not in params else "shape"
    name = params.get(key)
    if name not in NEIGHBOURHOODS:
        raise ValueError(f"params[{key!r}] must be one of {NEIGHBOURHOODS}; got {name!r}")
    return name


def phase_param(params: Mapping[str, Any]) -> str:
    """The stored grid phase; frames written before the phase option carry none: centred."""
    phase = params.get("phase", "centred")
    if phase not in GRID_PHASES:
        raise ValueError(f"params['phase'] must be one of {GRID_PHASES}; got {phase!r}")
    return phase
