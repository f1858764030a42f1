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

import numpy as np

from .._validate import short_repr
from ..acquisition import Acquisition
from ..limits import check_image_size, check_memory
from .interpolate import interpolate_cubic, interpolate_linear, interpolate_nearest
from .l1_tv2 import l1_tv2
from .registry import METHODS, RECONSTRUCTORS, reconstructor
from .result import ReconstructionInfo


def reconstruct(acquisition: Acquisition, *, method: str, callback=None, **options):
    """Reconstruct a dense depth map from ``acquisition`` with ``method`` (one of METHODS).

    ``options`` go to the method (its options record in :mod:`sparsescan.reconstruct.registry`):
    ``epsilon``, ``tol``, ``max_iterations`` for the L1-TV2 family; see
    :func:`sparsescan.reconstruct.admm.admm_wtct` for the ADMM ones. The interpolation methods
    take none.

    A method whose estimate is not finite everywhere (a penalty so large that its iteration
    overflows, ``gamma=1e308``) raises ``ValueError`` naming the options given, never returns it.
    """
    entry = reconstructor(method)
    if not isinstance(acquisition, Acquisition):
        raise TypeError(f"acquisition must be a sparsescan Acquisition; got {type(acquisition).__name__}")
    record = entry.options_from(options)
    check_samples(acquisition)
    check_memory(*acquisition.shape, stage=method, what=f"{method} reconstruction")
    given = entry.given(record)
    depth, info = entry.run(acquisition, callback=callback, **given)
    if not np.isfinite(depth).all():
        shown = ", ".join(f"{name}={short_repr(value)}" for name, value in given.items()
                          if isinstance(value, (int, float, str)))
        raise ValueError(f"{method} diverged: {int(np.count_nonzero(~np.isfinite(depth)))} pixels of its estimate "
                         f"are not finite ({shown or 'default options'}); use smaller weights or penalties")
    return depth, info


def check_samples(acquisition: Acquisition) -> None:
    """Refuse an acquisition no sampler could have made, before anything is allocated for it: an
    image over :mod:`sparsescan.limits`, an index outside it, or a value outside the
    normalised depth range [0, 1] (NaN marks a no-return).

    Parameters
    ----------
    acquisition
        The samples to reconstruct from.

    Raises
    ------
    ValueError
        The first of these defects, with what is allowed.
    """
    height, width = check_image_size(*acquisition.shape, what="acquisition image")
    indices, values = acquisition.indices, acquisition.values
    if indices.size == 0:
        raise ValueError("the acquisition holds no samples")
    if int(indices.min()) < 0 or int(indices.max()) >= height * width:
        raise ValueError(f"acquisition indices must lie in [0, {height * width}) for shape {height}x{width}; "
                         f"got range [{int(indices.min())}, {int(indices.max())}]")
    known = values[~np.isnan(values)]
    outside = int(np.count_nonzero(~((known >= 0.0) & (known <= 1.0))))  # inf is outside
    if outside:
        raise ValueError(f"{outside} of {values.size} sample values lie outside the normalised depth range [0, 1] "
                         f"(min {known.min():.6g}, max {known.max():.6g}); NaN marks a no-return")


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`reconstruct`.

    ``import sparsescan.reconstruct`` binds the package attribute ``sparsescan.reconstruct`` to
    this module, replacing the function of the same name; making the module callable keeps
    ``sparsescan.reconstruct(acq, method=...)`` working whatever was imported before.
    """

    def __call__(self, acquisition: Acquisition, *, method: str, callback=None, **options):
        return reconstruct(acquisition, method=method, callback=callback, **options)


sys.modules[__name__].__class__ = _CallableModule


__all__ = ["METHODS", "RECONSTRUCTORS", "ReconstructionInfo", "check_samples", "interpolate_cubic",
           "interpolate_linear", "interpolate_nearest", "l1_tv2", "reconstruct"]
