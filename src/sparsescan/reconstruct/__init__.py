"""Dense depth from an Acquisition: one entry point, ``reconstruct``, for every method.

Every method returns ``(depth, info)``: ``depth`` a float64 (H, W) map on the normalised [0, 1]
scale, ``info`` a :class:`ReconstructionInfo` (iterations, objective, wall time, ...).
No-return samples (NaN values) are left out of every data term.

Progress callback
-----------------
``callback(iteration, estimate, record)`` is called after each iteration (once, at the end, for
the interpolation methods): ``iteration`` counts from 1, ``estimate`` is the current (H, W)
map (do not modify it), ``record`` a dict with at least ``"objective"`` (None where the method
minimises nothing). Returning ``True`` asks an iterative solver to stop after this iteration.
"""

from __future__ import annotations

import sys
import types

from ..acquisition import Acquisition
from .interpolate import interpolate_cubic, interpolate_linear, interpolate_nearest
from .l1_tv2 import l1_tv2
from .registry import METHODS, RECONSTRUCTORS, reconstructor
from .result import ReconstructionInfo


def reconstruct(acquisition: Acquisition, *, method: str, callback=None, **options):
    """Reconstruct a dense depth map from ``acquisition`` with ``method`` (one of METHODS).

    ``options`` go to the method (the fields of its options record, ``RECONSTRUCTORS[method].options``):
    ``epsilon``, ``tol``, ``max_iterations`` for the L1-TV2 family; see
    :func:`sparsescan.reconstruct.admm.admm_wtct` for the ADMM ones. The interpolation methods
    take none. A loop checks its options once (``record = entry.options_from(options)``) and
    calls ``entry.run(acquisition, record, callback)``, which this function ends in.
    """
    entry = reconstructor(method)
    if not isinstance(acquisition, Acquisition):
        raise TypeError(f"acquisition must be a sparsescan Acquisition; got {type(acquisition).__name__}")
    return entry.run(acquisition, entry.options_from(options), callback)


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`reconstruct`.

    ``import sparsescan.reconstruct`` binds the package attribute ``sparsescan.reconstruct`` to
    this module, replacing the function of the same name; making the module callable keeps
    ``sparsescan.reconstruct(acq, method=...)`` working whatever was imported before.
    """

    def __call__(self, acquisition: Acquisition, *, method: str, callback=None, **options):
        return reconstruct(acquisition, method=method, callback=callback, **options)


sys.modules[__name__].__class__ = _CallableModule


__all__ = ["METHODS", "RECONSTRUCTORS", "ReconstructionInfo", "interpolate_cubic", "interpolate_linear",
           "interpolate_nearest", "l1_tv2", "reconstruct"]
