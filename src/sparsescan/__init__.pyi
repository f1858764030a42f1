# The public face of ``sparsescan``, loaded lazily (``__init__.py``): each name is imported from its
# module the first time it is used.
from . import pipeline as pipeline
from . import reconstruct as reconstruct
from ._version import __version__ as __version__
from .acquisition import Acquisition as Acquisition
from .budget import budget as budget
from .data import load_scene as load_scene
from .metrics import mse as mse, psnr as psnr, rmse as rmse
from .sampling import SAMPLERS as SAMPLERS, sample as sample
from .scene import Scene as Scene, scene_from_array as scene_from_array
from .sensor import SimulatedLidar as SimulatedLidar, Stage as Stage

__all__ = ["Acquisition", "SAMPLERS", "Scene", "SimulatedLidar", "Stage", "__version__", "budget", "load_scene",
           "mse", "pipeline", "psnr", "reconstruct", "rmse", "sample", "scene_from_array"]
