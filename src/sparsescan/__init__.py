"""sparsescan: adaptive depth acquisition for scanning LiDAR.

>>> import sparsescan
>>> scene = sparsescan.load_scene()            # built-in synthetic scene
>>> acq = sparsescan.sample(scene, "knn", ratio=0.2, k=4, neighbourhood="square", alpha=0.5, rng=1)
>>> acq.ratio_achieved, acq.memory_bits(8)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._version import __version__

from .acquisition import Acquisition
from .budget import budget
from .metrics import mse, psnr, rmse
from .sampling import SAMPLERS, sample
from .scene import Scene, scene_from_array
from .sensor import SimulatedLidar, Stage

if TYPE_CHECKING:
    import os
    from typing import Any


def load_scene(source: str | os.PathLike[str] | Scene | None = None, **options: Any) -> Scene:
    """A Scene from a registry name, a file path, or the built-in synthetic scene (None).

    Parameters
    ----------
    source : str, os.PathLike, Scene or None
        A registered scene name, a synthetic scene name, a depth file, a Scene (returned as it
        is), or None for the built-in synthetic scene.
    **options
        The keyword options of :func:`sparsescan.data.load_scene` (``data_dir``, ``unknown``,
        ``crop``).

    Returns
    -------
    Scene
        The loaded scene, depth normalised to [0, 1].
    """
    from .data import load_scene as _load_scene

    return _load_scene(source, **options)


# The subpackage is callable as its ``reconstruct`` function, so that ``sparsescan.reconstruct``
# is one object whether it was reached as an attribute or by ``import sparsescan.reconstruct``
# (which binds the package attribute to the module): ``sparsescan.reconstruct(acq, method=...)``
# returns (depth, ReconstructionInfo) any number of times, whatever was imported before.
from . import reconstruct  # noqa: E402


__all__ = ["Acquisition", "Scene", "SimulatedLidar", "Stage", "budget", "load_scene", "mse", "psnr",
           "reconstruct", "rmse", "sample", "scene_from_array", "SAMPLERS", "__version__"]
