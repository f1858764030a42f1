"""Every reconstructor the library has, listed once: the registry of the entries their solvers'
files declare (:class:`~sparsescan.reconstruct.reconstructor.Reconstructor`).

Adding a reconstructor is its own file (the solver, its options record and its entry) plus its
import and its name in the list below; ``reconstruct()``, the CLI's ``--reconstructor`` choices and options,
experiment specs and the two-stage sampler's intermediate step all read this table.
"""

from __future__ import annotations

from .._validate import check_choice
from .admm import ADMM_WT, ADMM_WTCT, AdmmWTCTOptions, AdmmWTOptions
from .biharmonic import BIHARMONIC, BiharmonicOptions
from .interpolate import CUBIC, LINEAR, NEAREST
from .l1_tv2 import L1_TV2, L1_TV2_DIAG, L1TV2Options
from .morphological import MORPHOLOGICAL, MorphologicalOptions
from .reconstructor import NoOptions, Reconstructor

RECONSTRUCTORS: dict[str, Reconstructor] = {entry.name: entry for entry in (
    NEAREST, LINEAR, CUBIC, BIHARMONIC, MORPHOLOGICAL, L1_TV2, L1_TV2_DIAG, ADMM_WT, ADMM_WTCT)}

#: Every reconstructor name, in the registry's order.
METHODS = tuple(RECONSTRUCTORS)


def reconstructor(name: str) -> Reconstructor:
    """The entry of ``name``; a ValueError lists the known methods.

    Parameters
    ----------
    name : str
        A registered reconstructor.

    Returns
    -------
    Reconstructor
        Its entry.

    Raises
    ------
    ValueError
        When ``name`` is not registered.
    """
    check_choice(name, name="method", choices=METHODS)
    return RECONSTRUCTORS[name]


__all__ = ["AdmmWTCTOptions", "AdmmWTOptions", "BiharmonicOptions", "L1TV2Options", "METHODS", "MorphologicalOptions",
           "NoOptions", "RECONSTRUCTORS", "Reconstructor", "reconstructor"]
